"""Monte Carlo validation of a plan on the ground-truth rover simulator.

Each of N runs tracks the plan's dense nominal reference in closed loop on
the *true* slip plant (riskplan.dynamics.simulator.SlipTerrain, not the
learned model), with its coloured process noise drawn afresh per run, and
with every obstacle's boundary displaced by delta_i ~ N(0, sigma_i) (its
clearance becomes d_i - delta_i), or by one world's fixed displacements
(riskplan.evaluation.worlds). A run collides when the rover disc meets a
displaced obstacle at any step.

Tracking: the Kanayama controller (riskplan.planning.tracking, gains as the
planners') with slip-adjusted feed-forward, as on the paper's rover: the
reference *velocity* (v_x, omega) of the dense plan is divided by the
learned steady-state gain g(v_r) = 1 + tau Phi(v_r)_{ii} of the nominal +
residual model (v = u + tau Phi(v) u at rest), so the commanded speed
compensates the slip the model has learned (riskplan.planning.tracking.slip_adjusted_feedforward).
The controller runs at the planner's step dt; the plant is integrated at
sub_dt with RK4.

Returned: collision rate with its 95% Wilson interval, and the RMS position
tracking error over all runs and steps (m).

Rare events (:func:`importance_monte_carlo`): plain Monte Carlo with no
collision in N runs only bounds the rate by about 3 / N, so confirming 1e-4
takes about 30 000 clean runs. Importance sampling draws the boundary
displacements from a proposal shifted toward the plan and weighs each run by
its exact likelihood ratio: an unbiased estimate with its standard error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from riskplan.dynamics import load_model
from riskplan.dynamics.simulator import PlantNoise, SlipTerrain, plant_step
from riskplan.evaluation.worlds import checked_displacement
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.planning.tracking import slip_adjusted_feedforward, tracked_command


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple:
    """95% Wilson score interval of a binomial proportion k/n."""
    if n <= 0:
        raise ValueError("wilson_interval: n must be > 0")
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    lo = 0.0 if k == 0 else min(p, max(0.0, centre - half))  # exact at the ends, never past p by rounding
    hi = 1.0 if k == n else max(p, min(1.0, centre + half))
    return lo, hi


def upper_bound95(k: int, n: int) -> float:
    """The exact (Clopper-Pearson) one-sided 95% upper bound of a binomial proportion with k hits in n runs: a
    bound with no hits too (1 - 0.05^(1/n), about 3 / n: the rule of three), where the normal approximation
    gives 0."""
    from scipy.stats import beta

    if n <= 0:
        raise ValueError("upper_bound95: n must be > 0")
    return 1.0 if k >= n else float(beta.ppf(0.95, k + 1, n - k))


@dataclass(frozen=True)
class MonteCarloResult:
    runs: int
    collisions: int
    collision_rate: float
    ci95: tuple
    rms_tracking_error_m: float
    max_tracking_error_m: float
    per_run_collided: np.ndarray  # (N,) bool
    seed: int

    @property
    def upper95(self) -> float:
        """The exact one-sided 95% upper bound of the collision probability (:func:`upper_bound95`)."""
        return upper_bound95(self.collisions, self.runs)


def _check(dense, runs: int) -> np.ndarray:
    dense = np.asarray(dense, dtype=float)
    if dense.ndim != 2 or dense.shape[1] != 6 or len(dense) < 2:
        raise ValueError(f"monte_carlo: expected dense (T, 6) with T >= 2, got {dense.shape}")
    if runs < 1:
        raise ValueError("monte_carlo: runs must be >= 1")
    return dense


def monte_carlo(scenario, dense, runs: int = 1000, seed: int = 0, model=None, terrain: SlipTerrain = SlipTerrain(),
                control=None, sub_steps: int = 5, progress: bool = False,
                displacement=None) -> MonteCarloResult:
    """Validate a plan's dense reference (T, 6) [t, x, y, theta, v_x, omega] over ``runs`` runs; ``control``
    (a riskplan._core.ControlOptions) gives the tracking gains, by default the planners'.

    ``displacement`` (n,) m: one world's boundary displacements, the same in every run
    (:func:`riskplan.evaluation.worlds.draw_displacements`), so the tracking noise is the only randomness (the
    same noise as without it, for the same seed); None (the default) draws delta ~ N(0, sigma) afresh per run."""
    dense = _check(dense, runs)
    if displacement is not None:
        displacement = checked_displacement(scenario, displacement, "monte_carlo")
    rng = np.random.default_rng(seed)
    sig = scenario.sigmas
    delta = rng.normal(0.0, 1.0, (runs, len(sig))) * sig   # drawn either way: a fixed world keeps the same noise
    if displacement is not None:
        delta = np.tile(displacement, (runs, 1))
    collided, sq_err, max_err = _runs(scenario, dense, delta, rng, model, terrain, control, sub_steps, progress)
    k = int(collided.sum())
    T = len(dense)
    return MonteCarloResult(runs=runs, collisions=k, collision_rate=k / runs, ci95=wilson_interval(k, runs),
                            rms_tracking_error_m=math.sqrt(sq_err / (runs * (T - 1))), max_tracking_error_m=max_err,
                            per_run_collided=collided, seed=seed)


def _runs(scenario, dense, delta, rng, model, terrain, control, sub_steps, progress, tracking: bool = True):
    """(collided (N,) bool, summed squared tracking error (m^2), max tracking error (m)) of N = len(delta) runs
    with boundary displacements ``delta`` (N, n) m; ``tracking`` False: the rover follows the reference
    exactly (no plant, no noise)."""
    model = model if model is not None else load_model()
    gains = control if control is not None else DEFAULT_CONTROL
    p = model.rover
    u_lo, u_hi = np.array([p.v_cmd_min, p.omega_cmd_min]), np.array([p.v_cmd_max, p.omega_cmd_max])
    N, T = len(delta), len(dense)
    h = float(dense[1, 0] - dense[0, 0]) / sub_steps
    ff = slip_adjusted_feedforward(model, dense)
    noise = PlantNoise(terrain, N, h, rng) if tracking else None
    x = np.tile(dense[0, 1:], (N, 1))
    collided = np.zeros(N, dtype=bool)
    sq_err, max_err = 0.0, 0.0
    sig = scenario.sigmas

    def check(x):
        nonlocal collided
        if len(sig):
            d = scenario.sdf(x[:, :2], per_obstacle=True) - delta
            collided |= np.any(d < 0.0, axis=1)

    check(x)
    bar = _progress_bar(T - 1) if progress else None
    for i in range(T - 1):
        if tracking:
            u = tracked_command(gains, x, dense[i, 1:4], ff[i], u_lo, u_hi)
            for _ in range(sub_steps):
                x = plant_step(terrain, x, u, noise.step(), h)
        else:
            x = np.tile(dense[i + 1, 1:], (N, 1))
        check(x)
        e = np.linalg.norm(x[:, :2] - dense[i + 1, 1:3], axis=1)
        sq_err += float(np.sum(e ** 2))
        max_err = max(max_err, float(e.max()))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return collided, sq_err, max_err


@dataclass(frozen=True)
class ImportanceResult:
    """A rare-event estimate of the collision probability (:func:`importance_monte_carlo`): ``estimate`` (the
    weighted mean, unbiased), ``relative_std_error`` (its standard error over the estimate; inf when it is 0),
    ``upper95`` (a one-sided 95% bound: :func:`importance_upper95`), ``runs``, ``hits`` (runs that collided
    under the proposal), ``shifted`` (indices of the obstacles with a proposal component), ``seed``; and
    ``collision_rate`` / ``ci95`` of the unweighted runs are not given: under the proposal they mean nothing."""

    runs: int
    hits: int
    estimate: float
    relative_std_error: float
    upper95: float
    shifted: tuple
    defensive: float
    rms_tracking_error_m: float
    seed: int


#: hits under the proposal from which the normal approximation of the importance estimate's bound is used
NORMAL_BOUND_HITS = 10


def importance_upper95(estimate: float, se: float, hits: int, runs: int, defensive: float) -> float:
    """A one-sided 95% upper bound of an importance-sampled probability. With at least NORMAL_BOUND_HITS hits,
    estimate + 1.645 standard errors (the weighted mean is then near normal). With fewer, where the normal
    approximation is no bound (0 with no hits), the exact one of the defensive mixture: every run draws from
    the plain distribution with probability ``defensive``, so it collides with probability at least defensive x
    p, and the Clopper-Pearson bound of the hits (:func:`upper_bound95`) over ``defensive`` bounds p."""
    if hits >= NORMAL_BOUND_HITS:
        return estimate + 1.6448536269514722 * se
    return min(1.0, max(estimate, upper_bound95(hits, runs) / defensive))


def importance_monte_carlo(scenario, dense, runs: int = 1000, seed: int = 0, model=None,
                           terrain: SlipTerrain = SlipTerrain(), control=None, sub_steps: int = 5,
                           progress: bool = False, defensive: float = 0.1, within_sigmas: float = 6.0,
                           tracking: bool = True) -> ImportanceResult:
    """The collision probability of a plan's dense reference (T, 6) by importance sampling of the boundary
    displacements, the Monte Carlo of :func:`monte_carlo` otherwise (the same plant, noise and tracker).

    Proposal: a defensive mixture (Hesterberg 1995). With probability ``defensive`` a run draws every
    delta_i ~ N(0, sigma_i), as plain Monte Carlo does; otherwise it picks one obstacle j among those whose
    closest approach c_j to the nominal reference (rover-disc clearance, m) is within ``within_sigmas`` sigma,
    each equally likely, and draws delta_j ~ N(c_j, sigma_j) (the mean shifted to where obstacle j meets the
    plan), the others as plain. Each run's weight is the exact likelihood ratio

        w = 1 / (defensive + (1 - defensive) / k sum_j exp((delta_j c_j - c_j^2 / 2) / sigma_j^2)),

    bounded by 1 / defensive, and the estimate mean(w 1[collided]) is unbiased. The tracking noise is drawn as
    in plain Monte Carlo (``tracking`` False: the rover follows the reference exactly, which leaves the
    boundary-only probability 1 - prod_i Phi(c_i / sigma_i), the independent reference of the tests)."""
    dense = _check(dense, runs)
    if not 0.0 < defensive <= 1.0:
        raise ValueError(f"importance_monte_carlo: defensive must be in (0, 1], got {defensive}")
    rng = np.random.default_rng(seed)
    sig = scenario.sigmas
    n = len(sig)
    c = scenario.sdf(dense[:, 1:3], per_obstacle=True).min(axis=0) if n else np.zeros(0)
    shifted = np.flatnonzero(c < within_sigmas * sig) if n else np.zeros(0, dtype=int)
    mu = np.maximum(c[shifted], 0.0)
    k = len(shifted)
    z = rng.normal(0.0, 1.0, (runs, n))
    delta = z * sig
    if k:
        pick = rng.integers(0, k, runs)
        plain = rng.uniform(size=runs) < defensive
        rows = np.flatnonzero(~plain)
        delta[rows, shifted[pick[rows]]] += mu[pick[rows]]
        s = sig[shifted]
        log_ratio = (delta[:, shifted] * mu - 0.5 * mu ** 2) / s ** 2   # log phi(d - mu) / phi(d), per component
        weights = 1.0 / (defensive + (1.0 - defensive) / k * np.exp(log_ratio).sum(axis=1))
    else:
        weights = np.ones(runs)
    collided, sq_err, _ = _runs(scenario, dense, delta, rng, model, terrain, control, sub_steps, progress, tracking)
    y = weights * collided
    estimate = float(y.mean())
    se = float(y.std(ddof=1) / math.sqrt(runs)) if runs > 1 else float("inf")
    rse = se / estimate if estimate > 0 else float("inf")
    T = len(dense)
    hits = int(collided.sum())
    mixture = defensive if k else 1.0   # no obstacle shifted: every run is a plain one
    return ImportanceResult(runs=runs, hits=hits, estimate=estimate, relative_std_error=rse,
                            upper95=importance_upper95(estimate, se, hits, runs, mixture),
                            shifted=tuple(int(i) for i in shifted),
                            defensive=defensive, rms_tracking_error_m=math.sqrt(sq_err / (runs * (T - 1))),
                            seed=seed)


def _progress_bar(total: int):
    from tqdm import tqdm

    return tqdm(total=total, desc="Monte Carlo", unit="step", leave=False, disable=None)
