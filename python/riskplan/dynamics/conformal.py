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

    def with_resolution(self, resolution) -> "ConformalSet":
        return ConformalSet(self.confidence, self.linear, self.angular, make_grid(self.linear, self.angular, resolution),
                            self.n_calibration, self.center, tuple(resolution), self.coverage, self.source)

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
        }

    def save(self, path) -> Path:
        """Write the conformal-set file atomically (riskplan.files)."""
        return write_json_atomic(path, self.to_document())


def calibrate(errors_cal: np.ndarray, errors_test: np.ndarray | None, confidence: float = 0.95,
              center=(0.0, 0.0), resolution=DEFAULT_RESOLUTION) -> ConformalSet:
    """Per-axis split-conformal bounds from calibration errors (n, 2); coverage on test errors (m, 2)."""
    errors_cal = np.asarray(errors_cal, dtype=float)
    c = np.asarray(center, dtype=float)
    q = np.array([conformal_quantile(np.abs(errors_cal[:, j] - c[j]), confidence) for j in range(2)])
    linear, angular = (c[0] - q[0], c[0] + q[0]), (c[1] - q[1], c[1] + q[1])
    coverage = {}
    if errors_test is not None and len(errors_test):
        inside = np.abs(np.asarray(errors_test) - c) <= q
        coverage = {"n_test": int(len(errors_test)), "linear": float(inside[:, 0].mean()),
                    "angular": float(inside[:, 1].mean()), "joint": float(inside.all(axis=1).mean())}
    return ConformalSet(float(confidence), tuple(map(float, linear)), tuple(map(float, angular)),
                        make_grid(linear, angular, resolution), int(len(errors_cal)), tuple(map(float, c)),
                        tuple(int(r) for r in resolution), coverage)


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
                        dict(coverage) if isinstance(coverage, dict) else {}, source)


def load_conformal(path=None) -> ConformalSet:
    """Read a conformal-set file (default: the bundled model's)."""
    path = Path(path) if path is not None else default_conformal_path()
    return parse_conformal(read_json(path, "conformal-set file"), str(path))
