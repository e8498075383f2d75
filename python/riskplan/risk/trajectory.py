"""Trajectory-level risk: the paper's joint collision risk R_traj."""

from __future__ import annotations

import numpy as np

from riskplan import _core


def cvar_kappa(alpha: float) -> float:
    """CVaR multiplier of a standard normal, kappa(alpha) = phi(Phi^{-1}(1 - alpha)) / alpha."""
    return _core.cvar_kappa(float(alpha))


def trajectory_risk(scenario, states) -> float:
    """R_traj = 1 - prod_{k=1..K} (1 - RiskMap(p_k)) over knots 1..K.

    ``states``: (K+1, >=2) knot states or positions (m); row 0, the start, is
    excluded as in the paper.
    """
    s = np.asarray(states, dtype=float)
    if s.ndim != 2 or s.shape[1] < 2 or s.shape[0] < 1:
        raise ValueError(f"states: expected shape (K+1, >=2), got {s.shape}")
    return float(scenario.field.trajectory_risk(np.ascontiguousarray(s[:, :2])))
