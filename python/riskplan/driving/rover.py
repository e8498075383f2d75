"""The simulated rover of a drive: the ground-truth plant, the pose the rover believes, and the tracking
controller that closes the loop on the belief.

- The plant is the Monte Carlo's (riskplan.dynamics.simulator.plant_step, RK4 at dt / ``sub_steps``) on the
  drive's terrain, with its coloured acceleration noise.
- The believed pose is the true one plus a localisation error that grows with the distance driven, as visual
  odometry's does ("1-2% of the distance travelled"): an odometry scale error s and a heading bias b, each drawn
  N(0, ``drift_per_m``) once per drive, turn each step's displacement dp into an error (s I + b J) dp (J the
  quarter turn). After D metres each axis is off by about ``drift_per_m`` D, along the track and across it: the
  rule every perceived sigma's drift term assumes (riskplan.perception.uncertainty.SigmaRule.drift_per_m).
  Heading and velocities are taken as measured well.
- The controller is the planners' Kanayama law with slip-adjusted feed-forward
  (riskplan.planning.tracking: slip_adjusted_feedforward and tracked_command, the Monte Carlo's own step), fed
  the *believed* pose: the rover follows its
  plan as it believes it is doing, so its true path carries the drift.
- A run collides when the rover disc meets an obstacle of the true world at any step.

Units: metres, seconds, radians.
"""

from __future__ import annotations

import numpy as np

from riskplan.dynamics.simulator import PlantNoise, SlipTerrain, plant_step
from riskplan.planning.tracking import slip_adjusted_feedforward, tracked_command


class Rover:
    """One rover on the true plant (module docstring); ``rng`` seeds its plant noise and its drift."""

    def __init__(self, start, model, control, terrain: SlipTerrain, drift_per_m: float, rng: np.random.Generator,
                 sub_steps: int = 5, sensor_rng: np.random.Generator | None = None):
        self.true = np.array(start, dtype=float)
        self.error = np.zeros(2)                     # believed - true position (m)
        self.model, self.control, self.terrain = model, control, terrain
        self.drift_per_m = float(drift_per_m)
        self.rng = rng
        # the odometry's scale error and heading bias (-, rad), for the whole drive
        self.scale_error, self.heading_bias = (rng.normal(0.0, self.drift_per_m, 2) if self.drift_per_m > 0
                                               else np.zeros(2))
        p = model.rover
        self.dt, self.sub = p.dt, int(sub_steps)
        self.u_lo, self.u_hi = np.array([p.v_cmd_min, p.omega_cmd_min]), np.array([p.v_cmd_max, p.omega_cmd_max])
        self.noise = PlantNoise(terrain, 1, self.dt / self.sub, rng)
        self.believed_log: list = []                 # (5,) the believed state after each step, in order
        # what the rover's own sensors log at every plant substep (riskplan.dynamics.online_conformal reads it): measured
        # v_x and omega (the motion sensors' noise, as in the training logs), the command, and the pose it
        # believes (odometry, with the position sensor's noise)
        self.sensor_rng = sensor_rng if sensor_rng is not None else np.random.default_rng(0)
        self.clock = 0.0
        self.sensor_log = {k: [] for k in ("t", "v_x", "omega", "v_cmd", "omega_cmd", "x", "y", "theta")}

    @property
    def believed(self) -> np.ndarray:
        """(5,) the pose the rover believes it is at, with its (measured) velocities."""
        b = self.true.copy()
        b[:2] += self.error
        return b

    def _step(self, u: np.ndarray) -> None:
        before = self.true[:2].copy()
        x = self.true[None, :]
        h = self.dt / self.sub
        t = self.terrain
        for _ in range(self.sub):
            x = plant_step(t, x, u[None, :], self.noise.step(), h)
            self.clock += h
            noise = self.sensor_rng.standard_normal(5) * (t.meas_v, t.meas_omega, t.meas_pos, t.meas_pos,
                                                          t.meas_theta)
            for k, v in (("t", self.clock), ("v_x", x[0, 3] + noise[0]), ("omega", x[0, 4] + noise[1]),
                         ("v_cmd", u[0]), ("omega_cmd", u[1]), ("x", x[0, 0] + self.error[0] + noise[2]),
                         ("y", x[0, 1] + self.error[1] + noise[3]), ("theta", x[0, 2] + noise[4])):
                self.sensor_log[k].append(float(v))
        self.true = x[0]
        dp = self.true[:2] - before
        self.error += self.scale_error * dp + self.heading_bias * np.array([-dp[1], dp[0]])
        self.believed_log.append(self.believed)

    def track(self, rows: np.ndarray, world) -> tuple:
        """Track dense reference rows (T, 6) for their T - 1 steps, on the belief; the true states after each
        step (T - 1, 5) and the index of the first step that meets the true ``world`` (None when none)."""
        ff = slip_adjusted_feedforward(self.model, rows) if len(rows) >= 2 else np.zeros((0, 2))
        # a generator: each command is computed from the pose the step before it left (closed loop)
        return self._run((tracked_command(self.control, self.believed, rows[i, 1:4], ff[i], self.u_lo, self.u_hi)
                          for i in range(len(rows) - 1)), world)

    def hold(self, steps: int, world) -> tuple:
        """Command a stop for ``steps`` steps (the rover brakes, then stands); as :meth:`track`."""
        return self._run([np.zeros(2)] * int(steps), world)

    def _run(self, commands, world) -> tuple:
        """Step the plant once per command (an iterable, drawn one step at a time); (true states (n, 5), index of
        the first step that meets ``world``, or None)."""
        out, hit = [], None
        for i, u in enumerate(commands):
            self._step(u)
            out.append(self.true.copy())
            if hit is None and len(world.obstacles) and world.sdf(self.true[None, :2])[0] < 0.0:
                hit = i
        return np.array(out).reshape(-1, 5), hit

    def take_log(self) -> dict:
        """The sensor log rows since the last call (columns of equal length), emptied."""
        out = {k: np.asarray(v) for k, v in self.sensor_log.items()}
        for v in self.sensor_log.values():
            v.clear()
        return out


def braking_path(model, state, seconds: float = 1.5) -> np.ndarray:
    """(n + 1, 5) the nominal model's states when the rover commands a stop at ``state`` (5,): where it comes to
    rest. A committed prefix ends where this path is clear."""
    n = max(1, int(round(seconds / model.rover.dt)))
    return np.asarray(model.rover_model().rollout(np.asarray(state, dtype=float), np.zeros(2), n, np.zeros(2)))


__all__ = ["Rover", "braking_path"]
