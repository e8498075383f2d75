"""The gains and effort weights (their one definition is C++'s ControlOptions,
``riskplan._core.ControlOptions``, defaults included; AO-RRT's options and the
refiners' nest it as ``options.control``) and the control effort as the Python
side computes it.

The effort of commands u_k (m/s, rad/s) held for dt_k seconds is
sum_k (R_v v_k^2 + R_omega omega_k^2) dt_k: the paper's control cost, the
effort part of AO-RRT's edge cost, and the quadratic term of SCP's objective
(whose Hessian is 2 diag(:func:`effort_coefficients`)). Its C++ twin is
``riskplan::planning::controlEffort``; tests/python/test_one_definition.py
holds them equal.
"""

from __future__ import annotations

import numpy as np

from riskplan import _core

#: the defaults every planner, refiner and the Monte Carlo validation start from
DEFAULT_CONTROL = _core.ControlOptions()


def effort_coefficients(durations, control: "_core.ControlOptions") -> np.ndarray:
    """(K, 2) [R_v dt_k, R_omega dt_k]: effort = sum(coefficients * u**2); R_v (s/m^2) and R_omega (s/rad^2)
    from ``control``."""
    dt = np.asarray(durations, dtype=float).reshape(-1)
    return np.stack([control.effort_weight_v * dt, control.effort_weight_omega * dt], axis=1)


def control_effort(controls, durations, control: "_core.ControlOptions") -> float:
    """sum_k (R_v v_k^2 + R_omega omega_k^2) dt_k of controls (K, 2) held for durations (K,) s."""
    u = np.asarray(controls, dtype=float).reshape(-1, 2)
    return float(np.sum(effort_coefficients(durations, control) * u ** 2))
