"""The disturbance set M kept honest while the rover drives: adaptive conformal inference on the rover's own log,
and a detector for terrain the model never saw.

The split-conformal set M (riskplan.dynamics.conformal) covers 95% of the learned model's errors *on the terrain it
was calibrated on*. On sand that slips more, or a slope that pulls sideways, it no longer does, and both
collision_probability and the Monte Carlo of the training plant are then wrong together. The rover logs what it
does at the plant's measurement rate (100 Hz: measured v_x and omega with the motion sensors' noise, and the
commands, riskplan.driving.rover); each cycle :class:`OnlineConformal` turns the new rows into residual errors
e = d_target - Phi(v)u exactly as calibration did (riskplan.dynamics.targets, riskplan.dynamics.training), and:

- **Adaptive conformal inference** (Gibbs & Candes 2021), per axis j: the set is [c_j - q_j, c_j + q_j] with c_j the
  median and q_j the (1 - alpha_j,t) empirical quantile of |e - c_j| over the last ``window_s`` seconds of errors
  (the calibrated centre and bound until ``min_samples`` have come in). Each new error is scored against the set
  made from the errors before it (remade once per cycle), err_t = 1[|e_t - c_j| > q_j], and the level is steered
  by

      alpha_{j,t+1} = alpha_{j,t} + gamma (alpha - err_t),    alpha = 1 - confidence (0.05),

  which holds the long-run miscoverage at alpha whatever the errors do (ACI's guarantee: |mean(err) - alpha| <=
  (max(alpha_1, 1 - alpha_1) + gamma) / (gamma T) after T errors). By default (``shrink`` off) the set never
  shrinks inside the calibrated one, so its miscoverage is at most ACI's. The sustained set that collision_probability
  integrates over is the same split conformal on the means of the window's 1 s blocks once 19 of them have come
  in (the 95% rank needs 19), and the calibrated one scaled by q_t / q_0 before.
- **Shift detector**: a CUSUM over 1 s blocks, S_t = max(0, S_{t-1} + miss_t - k), flagging "terrain outside the
  model" once S_t > h. A block misses when the mean of its errors leaves the *calibrated* sustained set (on the
  training terrain about 5-10% of blocks do, on sand about 45%), or when the rover's mean sideways velocity over
  it, from its logged poses (v_lat = -sin(theta) x' + cos(theta) y', which a unicycle never has and the model
  knows nothing of), exceeds ``lateral_sigmas`` times what the position sensor's noise alone gives a block
  (sqrt(2) meas_pos / block_s): a side slope's creep (benchmarks/bench_terrain.py measures how fast it fires and
  how often it fires falsely). Beside it, a standardised one-sided CUSUM on each block's **slip gain** g (the mean
  measured speed over the block against that of a shadow of the learned model run on the logged commands since
  the log began, about 1 on the terrain it learned): S_g = max(0, S_g + clip((1 - g) / sigma_g, -3,
  3) - k_g), flagging once S_g > h_g. Sand changes the gain at once (its slip is in the speed the rover reaches
  for a command), where the block-mean test of the acceleration errors sees it only while the rover speeds up.

Units: m/s^2 and rad/s^2 for errors, seconds.
"""

from __future__ import annotations

import numpy as np

from riskplan.dynamics.conformal import ConformalSet, conformal_quantile, make_grid


class OnlineConformal:
    """The online M and the shift detector of one drive (module docstring). ``options``: its settings (gamma,
    window_s, min_samples, block_s, lateral_sigmas, detector_k, detector_h, shrink), as the drive's table
    riskplan.driving.options.AdaptiveOptions holds them."""

    def __init__(self, model, conformal: ConformalSet, options, rate_hz: float,
                 position_noise_m: float = 0.002):
        self.model, self.base, self.o = model, conformal, options
        self.alpha = 1.0 - conformal.confidence
        self.rate = float(rate_hz)
        self.c0 = np.asarray(conformal.center, dtype=float)
        self.q0 = np.array([conformal.linear[1] - self.c0[0], conformal.angular[1] - self.c0[1]])
        sus = conformal.sustained or {"linear": conformal.linear, "angular": conformal.angular,
                                      "window_s": options.block_s}
        self.sus_lo = np.array([sus["linear"][0], sus["angular"][0]])
        self.sus_hi = np.array([sus["linear"][1], sus["angular"][1]])
        self.log = {k: [] for k in ("t", "v_x", "omega", "v_cmd", "omega_cmd", "x", "y", "theta")}
        self.lateral_bound = options.lateral_sigmas * np.sqrt(2.0) * position_noise_m / options.block_s  # m/s
        self.lateral_blocks = 0
        self.gain_blocks = 0
        self.slip_cusum = 0.0
        self._rover = model.rover_model()
        self._shadow = None                           # the learned model's state run on the commands (slip gain)
        self._per = int(round(options.block_s * rate_hz))
        self.shift_by = ""                            # which test fired: "block errors" or "slip gain"
        self.gains: list = []                         # every block's slip gain ratio (None: too slow to tell)
        self.errors = np.zeros((0, 2))
        self.error_t = np.zeros(0)
        self.level = np.full(2, self.alpha)          # alpha_{j,t}
        self.center, self.q = self.c0.copy(), self.q0.copy()
        self.scored = 0                               # errors scored against the adaptive set
        self.missed = np.zeros(2, dtype=int)          # ... and how many fell outside it, per axis
        self.missed_fixed = np.zeros(2, dtype=int)    # ... outside the calibrated M
        self.cusum = 0.0
        self.blocks_done = 0
        self.shift_t: float | None = None
        self._done_rows = 0

    def add(self, rows: dict) -> None:
        """Append log rows (columns t, v_x, omega, v_cmd, omega_cmd of equal length, 1 / rate_hz apart) and take in
        the errors they complete."""
        for k in self.log:
            self.log[k].extend(np.asarray(rows.get(k, []), dtype=float).tolist())
        self._update()

    def _update(self) -> None:
        from riskplan.dynamics.logs import LogError
        from riskplan.dynamics.targets import residual_targets
        from riskplan.dynamics.training import model_errors

        n = len(self.log["t"])
        context = int(2 * self.rate)                  # re-smooth a little of the past so the window is whole
        start = max(0, self._done_rows - context)
        part = {k: np.asarray(v[start:]) for k, v in self.log.items()}
        try:
            data = residual_targets(part, self.model.rover)
        except LogError:
            return                                    # too few rows yet for the smoothing window
        new = data.t > (self.error_t[-1] if len(self.error_t) else -np.inf) + 0.5 / self.rate
        if not new.any():
            return
        e = model_errors(self.model, data.take(np.flatnonzero(new)))
        self._score(e, data.t[new])
        self._done_rows = n

    def _score(self, e: np.ndarray, t: np.ndarray) -> None:
        """Score the new errors against the set made before them, step the levels once per error, then remake the
        set from the window (once per batch: every error is still scored by a set of the past alone)."""
        o = self.o
        out = np.abs(e - self.center) > self.q                   # (n, 2)
        self.missed += out.sum(axis=0)
        self.missed_fixed += (np.abs(e - self.c0) > self.q0).sum(axis=0)
        self.scored += len(e)
        for row in out:
            self.level = np.clip(self.level + o.gamma * (self.alpha - row), 1e-4, 0.5)
        self.errors = np.vstack([self.errors, e])
        self.error_t = np.concatenate([self.error_t, t])
        keep = self.error_t >= self.error_t[-1] - o.window_s
        self.errors, self.error_t = self.errors[keep], self.error_t[keep]
        if len(self.errors) >= o.min_samples:
            center = np.median(self.errors, axis=0)
            q = np.array([np.quantile(np.abs(self.errors[:, j] - center[j]), 1.0 - self.level[j]) for j in range(2)])
            if not o.shrink:  # never inside the calibrated set: the union's half-width about the new centre
                q = np.maximum(q, np.abs(center - self.c0) + self.q0)
            self.center, self.q = center, q
        self._detect()

    def _block_means(self) -> np.ndarray:
        """(B, 2) means of the window's whole blocks of block_s seconds, oldest first."""
        if not len(self.error_t):
            return np.zeros((0, 2))
        b = np.floor(self.error_t / self.o.block_s).astype(int)
        last = int(b.max())
        full = [k for k in np.unique(b) if k < last]  # the newest block may be partial
        return np.array([self.errors[b == k].mean(axis=0) for k in full]).reshape(-1, 2)

    def _lateral_block_means(self) -> list:
        """Mean sideways velocity (m/s) of each whole block of the pose log not yet taken: the sideways part of the
        displacement over the block, in the frame of the mean heading, over its duration."""
        t = np.asarray(self.log["t"])
        if len(t) < 2 or not len(self.log["x"]):
            return []
        out = []
        per = int(round(self.o.block_s * self.rate))
        while (self.lateral_blocks + 1) * per < len(t):
            a, b = self.lateral_blocks * per, (self.lateral_blocks + 1) * per
            x, y, th = (np.asarray(self.log[k][a:b + 1]) for k in ("x", "y", "theta"))
            mid = 0.5 * (th[1:] + th[:-1])
            lat = -np.sin(mid) * np.diff(x) + np.cos(mid) * np.diff(y)
            out.append(float(lat.sum() / (t[b] - t[a])))
            self.lateral_blocks += 1
        return out

    def _gain_block_ratios(self) -> list:
        """The slip gain of each whole block of the log not yet taken: the rover's mean measured speed over the block
        against the mean speed of a shadow of the learned model that runs on the logged commands (one per model step)
        from the log's first measured velocities, never reset, so its speed is what the model says the commands
        reach on the terrain it learned; None where a commanded speed falls below ``gain_min_speed`` (a rover that
        barely moves, or reverses, says little of its slip)."""
        t = np.asarray(self.log["t"])
        per = int(round(self.o.block_s * self.rate))
        sub = max(1, int(round(self.model.rover.dt * self.rate)))
        out = []
        while (self.gain_blocks + 1) * per < len(t):
            a, b = self.gain_blocks * per, (self.gain_blocks + 1) * per
            self.gain_blocks += 1
            if self._shadow is None:
                self._shadow = np.array([0.0, 0.0, 0.0, np.mean(self.log["v_x"][a:a + sub]),
                                         np.mean(self.log["omega"][a:a + sub])])
            v_cmd, w_cmd = np.asarray(self.log["v_cmd"][a:b]), np.asarray(self.log["omega_cmd"][a:b])
            predicted = []
            for k in range(0, b - a, sub):
                self._shadow = np.asarray(self._rover.rollout(self._shadow, np.array([v_cmd[k], w_cmd[k]]), 1,
                                                              np.zeros(2)))[-1]
                self._shadow[:3] = 0.0   # the speed alone matters: no pose to drift
                predicted.append(self._shadow[3])
            if v_cmd.min() < self.o.gain_min_speed:  # forward at least this fast throughout
                out.append(None)
                continue
            out.append(float(np.mean(self.log["v_x"][a:b]) / max(abs(np.mean(predicted)), 1e-9)))
        return out

    def _detect(self) -> None:
        means = self._block_means()
        total = int(np.floor(self.error_t[-1] / self.o.block_s)) if len(self.error_t) else 0
        new = means[max(0, len(means) - max(0, total - self.blocks_done)):] if total > self.blocks_done else []
        lateral = self._lateral_block_means()
        gains = self._gain_block_ratios()
        self.gains += gains
        for g in gains:  # every block's gain, as the log completes it: standardised, one-sided (sand lowers it)
            if g is not None:
                z = float(np.clip((1.0 - g) / self.o.slip_gain_sigma, -3.0, 3.0))
                self.slip_cusum = max(0.0, self.slip_cusum + z - self.o.slip_cusum_k)
                if self.shift_t is None and self.slip_cusum > self.o.slip_cusum_h:
                    self.shift_t, self.shift_by = float(self.log["t"][self.gain_blocks * self._per - 1]), "slip gain"
        for i, m in enumerate(new):
            miss = bool(((m < self.sus_lo) | (m > self.sus_hi)).any())
            if i < len(lateral):
                miss = miss or abs(lateral[i]) > self.lateral_bound
            self.cusum = max(0.0, self.cusum + miss - self.o.detector_k)
            if self.shift_t is None and self.cusum > self.o.detector_h:
                self.shift_t, self.shift_by = float(self.error_t[-1]), "block errors"
        self.blocks_done = max(self.blocks_done, total)

    @property
    def shifted(self) -> bool:
        return self.shift_t is not None

    def coverage(self) -> dict:
        """The fraction of the errors scored so far inside the adaptive set (each against the set of the errors
        before it) and inside the calibrated M, per axis and joint-free: {"adaptive": [l, e], "fixed": [l, e],
        "errors": n}."""
        n = max(self.scored, 1)
        return {"adaptive": (1.0 - self.missed / n).tolist(), "fixed": (1.0 - self.missed_fixed / n).tolist(),
                "errors": int(self.scored)}

    def current(self) -> ConformalSet:
        """M now: the adaptive bounds, with the sustained set of the window's block means (the calibrated one,
        scaled by q / q0 and moved by the centre's shift, before 19 blocks are in)."""
        c, q = self.center, self.q
        linear, angular = (float(c[0] - q[0]), float(c[0] + q[0])), (float(c[1] - q[1]), float(c[1] + q[1]))
        means = self._block_means()
        conf = self.base.confidence
        if len(means) >= 19:
            qs = [conformal_quantile(np.abs(means[:, j] - c[j]), conf) for j in range(2)]
            lo, hi = c - qs, c + qs
        else:
            scale = q / self.q0
            mid0 = 0.5 * (self.sus_lo + self.sus_hi)
            half0 = 0.5 * (self.sus_hi - self.sus_lo)
            lo, hi = mid0 + (c - self.c0) - half0 * scale, mid0 + (c - self.c0) + half0 * scale
        sustained = {"window_s": self.o.block_s, "n_windows": int(len(means)),
                     "linear": [float(lo[0]), float(hi[0])], "angular": [float(lo[1]), float(hi[1])]}
        return ConformalSet(conf, linear, angular, make_grid(linear, angular, self.base.resolution),
                            int(len(self.errors)), (float(c[0]), float(c[1])), self.base.resolution, {},
                            source="online (riskplan.dynamics.online_conformal)", sustained=sustained)

    def changed_since(self, other: ConformalSet) -> float:
        """The largest change of M's bounds or centre from ``other``'s, as a fraction of the calibrated
        half-width of its axis."""
        now = self.current()
        d = [abs(now.linear[i] - other.linear[i]) / self.q0[0] for i in range(2)]
        d += [abs(now.angular[i] - other.angular[i]) / self.q0[1] for i in range(2)]
        return float(max(d))


__all__ = ["OnlineConformal"]
