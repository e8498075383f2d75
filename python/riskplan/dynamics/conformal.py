"""The disturbance set M of the paper's eq. (2) by split conformal prediction
(Lindemann et al. 2023).

On a calibration set disjoint from the training data, the residual error of
each axis is e = d_target - Phi(v)u (linear: m/s^2, angular: rad/s^2). With a
centre c per axis fixed before calibration (the median validation error
stored in the model file, 0 if absent) the score is |e - c|, and at
confidence 1 - delta the bound is the ceil((n+1)(1-delta))-th smallest score
q (infinite, refused here, when that rank exceeds n: at 95% n >= 19). Then
for a fresh exchangeable sample, P(|e - c| <= q) >= 1 - delta per axis, and

    M = {l_min..l_max} x {e_min..e_max},  [l_min, l_max] = c_l -+ q_l,  [e_min, e_max] = c_e -+ q_e

gridded at ``resolution`` = (n_l, n_e) points per axis (default 3 x 3: the
corners, edge midpoints and centre of the box, M = 9).

The sustained set: M bounds one sample's error, most of which is noise that
the closed loop averages out. What moves a tracked rover off its plan is the
error that persists. So the same split conformal is also run on the means of
the errors over windows of ``window_s`` seconds (default 1 s, the settling
scale of the tracking loop: 1/k_x = 0.5 s along track, about 1.6 s across
it at 0.25 m/s), whole windows inside contiguous calibration runs only:
``sustained = {"window_s", "n_windows", "linear", "angular"}``, the same
centre, the same confidence. riskplan.planning.collision_probability
takes its tracking spread from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.files import dumps_json, read_json, write_json_atomic

FORMAT = "riskplan.conformal/1"
DEFAULT_RESOLUTION = (3, 3)
DEFAULT_SUSTAINED_WINDOW_S = 1.0


def default_conformal_path() -> Path:
    """The conformal set of the bundled model."""
    return Path(str(resources.files("riskplan") / "models" / "default_conformal.json"))


def min_calibration_size(confidence: float) -> int:
    """Smallest n with ceil((n+1) confidence) <= n."""
    n = 1
    while math.ceil((n + 1) * confidence) > n:
        n += 1
    return n


def conformal_quantile(scores, confidence: float) -> float:
    """The ceil((n+1)(1-delta))-th smallest score, confidence = 1 - delta."""
    if not 0.0 < confidence < 1.0:
        raise RiskplanError(f"confidence must be in (0, 1), got {confidence}")
    s = np.sort(np.asarray(scores, dtype=float))
    n = len(s)
    k = math.ceil((n + 1) * confidence)
    if k > n:
        raise RiskplanError(f"too few calibration samples: {n}; confidence {confidence:g} needs at least "
                            f"{min_calibration_size(confidence)}")
    return float(s[k - 1])


def make_grid(linear, angular, resolution=DEFAULT_RESOLUTION) -> np.ndarray:
    """The grid M over [l_min, l_max] x [e_min, e_max], shape (n_l * n_e, 2), l varying slowest."""
    n_l, n_e = (int(r) for r in resolution)
    if n_l < 1 or n_e < 1:
        raise RiskplanError(f"grid resolution must be >= 1 per axis, got {resolution}")
    ls = np.linspace(linear[0], linear[1], n_l) if n_l > 1 else np.array([0.5 * (linear[0] + linear[1])])
    es = np.linspace(angular[0], angular[1], n_e) if n_e > 1 else np.array([0.5 * (angular[0] + angular[1])])
    L, E = np.meshgrid(ls, es, indexing="ij")
    return np.stack([L.ravel(), E.ravel()], axis=1)


@dataclass(frozen=True)
class ConformalSet:
    """The set M: per-axis bounds, the grid (M, 2), and how it was calibrated."""

    confidence: float
    linear: tuple  # (l_min, l_max) m/s^2
    angular: tuple  # (e_min, e_max) rad/s^2
    grid: np.ndarray  # (M, 2)
    n_calibration: int
    center: tuple = (0.0, 0.0)
    resolution: tuple = DEFAULT_RESOLUTION
    coverage: dict = field(default_factory=dict, compare=False)
    source: str = field(default="<memory>", compare=False)
    sustained: dict = field(default_factory=dict)  # {"window_s", "n_windows", "linear", "angular"}; {} if not calibrated

    def to_document(self) -> dict:
        return {
            "format": FORMAT,
            "confidence": self.confidence,
            "linear": list(self.linear),
            "angular": list(self.angular),
            "grid": np.asarray(self.grid).tolist(),
            "resolution": list(self.resolution),
            "n_calibration": self.n_calibration,
            "center": list(self.center),
            "coverage": self.coverage,
            **({"sustained": dict(self.sustained)} if self.sustained else {}),
        }

    def tracking_spread(self) -> "_core.TrackingSpread":
        """The spread riskplan.planning.collision_probability integrates over: the sustained set, or M's whole box
        for a file without one (C++ io::trackingSpread, the one rule)."""
        from riskplan import _core

        return _core.tracking_spread_json(dumps_json(self.to_document(), indent=None), self.source)

    def save(self, path) -> Path:
        """Write the conformal-set file atomically (riskplan.files)."""
        return write_json_atomic(path, self.to_document())


def _window_means(errors: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    """(n_windows, 2) means of errors (n, 2) sampled at times t (n,) s over whole windows of window_s: the samples are
    cut into runs at gaps over 1.5 sample periods, each run into consecutive windows; a run's tail is dropped."""
    if len(t) < 2:
        return np.zeros((0, 2))
    dt = float(np.median(np.diff(t)))
    per = int(round(window_s / dt)) if dt > 0 else 0
    if per < 1:
        raise RiskplanError(f"sustained window {window_s:g} s is shorter than the sample period {dt:g} s")
    cuts = np.flatnonzero(np.diff(t) > 1.5 * dt) + 1
    means = []
    for run in np.split(np.arange(len(t)), cuts):
        whole = len(run) // per
        if whole:
            means.append(errors[run[:whole * per]].reshape(whole, per, 2).mean(axis=1))
    return np.concatenate(means) if means else np.zeros((0, 2))


def sustained_bounds(errors_cal: np.ndarray, t_cal: np.ndarray, confidence: float, center,
                     window_s: float = DEFAULT_SUSTAINED_WINDOW_S) -> dict:
    """The sustained set (module docstring) from calibration errors (n, 2) at times t_cal (n,) s; {} when there are
    too few whole windows for the confidence (the document then has no "sustained" key)."""
    if not (np.isfinite(window_s) and window_s > 0):
        raise RiskplanError(f"sustained window must be > 0 s, got {window_s}")
    c = np.asarray(center, dtype=float)
    means = _window_means(np.asarray(errors_cal, dtype=float), np.asarray(t_cal, dtype=float), window_s)
    if len(means) < min_calibration_size(confidence):
        return {}
    q = [conformal_quantile(np.abs(means[:, j] - c[j]), confidence) for j in range(2)]
    return {"window_s": float(window_s), "n_windows": int(len(means)),
            "linear": [float(c[0] - q[0]), float(c[0] + q[0])], "angular": [float(c[1] - q[1]), float(c[1] + q[1])]}


def calibrate(errors_cal: np.ndarray, errors_test: np.ndarray | None, confidence: float = 0.95,
              center=(0.0, 0.0), resolution=DEFAULT_RESOLUTION, t_cal: np.ndarray | None = None,
              window_s: float = DEFAULT_SUSTAINED_WINDOW_S) -> ConformalSet:
    """Per-axis split-conformal bounds from calibration errors (n, 2); coverage on test errors (m, 2); with the
    calibration samples' times t_cal (n,) s, also the sustained set over windows of window_s."""
    errors_cal = np.asarray(errors_cal, dtype=float)
    c = np.asarray(center, dtype=float)
    q = np.array([conformal_quantile(np.abs(errors_cal[:, j] - c[j]), confidence) for j in range(2)])
    linear, angular = (c[0] - q[0], c[0] + q[0]), (c[1] - q[1], c[1] + q[1])
    coverage = {}
    if errors_test is not None and len(errors_test):
        inside = np.abs(np.asarray(errors_test) - c) <= q
        coverage = {"n_test": int(len(errors_test)), "linear": float(inside[:, 0].mean()),
                    "angular": float(inside[:, 1].mean()), "joint": float(inside.all(axis=1).mean())}
    sustained = sustained_bounds(errors_cal, t_cal, confidence, c, window_s) if t_cal is not None else {}
    return ConformalSet(float(confidence), tuple(map(float, linear)), tuple(map(float, angular)),
                        make_grid(linear, angular, resolution), int(len(errors_cal)), tuple(map(float, c)),
                        tuple(int(r) for r in resolution), coverage, sustained=sustained)


def parse_conformal(doc, source: str = "<memory>") -> ConformalSet:
    """Validate a conformal-set document with the C++ reader's rules (riskplan::io::parseConformal, one
    validator for both languages): the format key, confidence in (0, 1), finite ordered bounds, a grid of
    n_l * n_e points inside its box."""
    from riskplan import _core

    try:
        c = _core.parse_conformal_json(dumps_json(doc, indent=None), source)
    except ValueError as e:
        raise RiskplanError(str(e)) from None
    coverage = doc.get("coverage", {})
    return ConformalSet(float(c["confidence"]), tuple(c["linear"]), tuple(c["angular"]), np.asarray(c["grid"]),
                        int(c["n_calibration"]), tuple(c["center"]), tuple(int(r) for r in c["resolution"]),
                        dict(coverage) if isinstance(coverage, dict) else {}, source, _sustained(c.get("sustained")))


def _sustained(sv) -> dict:
    """The reader's sustained set in the form calibrate() writes (lists), so a saved set loads back equal."""
    if not sv:
        return {}
    return {"window_s": float(sv["window_s"]), "n_windows": int(sv["n_windows"]),
            "linear": [float(v) for v in sv["linear"]], "angular": [float(v) for v in sv["angular"]]}


def load_conformal(path=None) -> ConformalSet:
    """Read a conformal-set file (default: the bundled model's)."""
    path = Path(path) if path is not None else default_conformal_path()
    return parse_conformal(read_json(path, "conformal-set file"), str(path))
