"""Trajectory metrics shared by every stage (AO-RRT, SCP, Ipopt).

- ``joint_collision_risk``: the paper's R_traj over knots 1..K of ``states``.
- ``control_cost``: sum_k (R_v v_cmd_k^2 + R_omega omega_cmd_k^2) dt_k, the
  control effort integral of the piecewise-constant commands (s m^2/s^2 units
  weighted by R).
- ``min_clearance``: the smallest rover-disc clearance d(p) over the dense
  nominal substeps (m); negative means overlap with a nominal obstacle.
"""

from __future__ import annotations

import numpy as np

from riskplan.risk import trajectory_risk


def control_cost(controls, durations, effort_weight_v: float = 1.0, effort_weight_omega: float = 0.1) -> float:
    u = np.asarray(controls, dtype=float).reshape(-1, 2)
    dt = np.asarray(durations, dtype=float).reshape(-1)
    return float(np.sum((effort_weight_v * u[:, 0] ** 2 + effort_weight_omega * u[:, 1] ** 2) * dt))


def trajectory_metrics(scenario, states, controls, durations, dense, plan_time_s: float,
                       effort_weight_v: float = 1.0, effort_weight_omega: float = 0.1) -> dict:
    states = np.asarray(states)
    dense = np.asarray(dense)
    return {
        "joint_collision_risk": trajectory_risk(scenario, states),
        "control_cost": control_cost(controls, durations, effort_weight_v, effort_weight_omega),
        "min_clearance": float(np.min(scenario.sdf(dense[:, 1:3]))) if scenario.obstacles else float("inf"),
        "plan_time_s": float(plan_time_s),
        "duration_s": float(np.sum(durations)),
        "knots": int(len(states)),
    }
