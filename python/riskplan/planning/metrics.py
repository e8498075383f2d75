"""Trajectory metrics shared by every stage (AO-RRT, SCP, Ipopt), computed by
their one definition in C++ (``riskplan::planning::trajectoryMetrics``, which
``riskplan_plan`` writes too):

- ``joint_collision_risk``: the paper's R_traj over knots 1..K of ``states``.
- ``control_cost``: sum_k (R_v v_cmd_k^2 + R_omega omega_cmd_k^2) dt_k, the
  control effort integral of the piecewise-constant commands (s m^2/s^2 units
  weighted by R).
- ``min_clearance``: the smallest rover-disc clearance d(p) over the dense
  nominal substeps (m); negative means overlap with a nominal obstacle; inf
  with no obstacles (written as null in JSON).
- ``plan_time_s``, ``duration_s``, ``knots``.
"""

from __future__ import annotations

import numpy as np

from riskplan import _core
from riskplan.planning.control import DEFAULT_CONTROL


def trajectory_metrics(scenario, states, controls, durations, dense, plan_time_s: float,
                       control: "_core.ControlOptions" = DEFAULT_CONTROL) -> dict:
    """states (K+1, 5), controls (K, 2), durations (K,) s, dense (N, 6); ``control`` gives the effort weights."""
    m = _core.trajectory_metrics(scenario.field, np.asarray(states, dtype=float), np.asarray(controls, dtype=float),
                                 np.asarray(durations, dtype=float), np.asarray(dense, dtype=float), control)
    return {
        "joint_collision_risk": float(m.joint_collision_risk),
        "control_cost": float(m.control_cost),
        "min_clearance": float(m.min_clearance),
        "plan_time_s": float(plan_time_s),
        "duration_s": float(m.duration_s),
        "knots": int(m.knots),
    }
