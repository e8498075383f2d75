"""The metrics of one stage of a plan (AO-RRT, SCP, Ipopt), built in one place:
:func:`stage_metrics`, which calls their C++ definition
(``riskplan::planning::stageMetrics``, which ``riskplan_plan`` writes too).

Every stage of one plan is reported on the scale of ``scoring``, the AO-RRT
options of the plan's first stage:

- ``joint_collision_risk``: the paper's R_traj over knots 1..K of the states.
- ``control_cost``: sum_k (R_v v_cmd_k^2 + R_omega omega_cmd_k^2) dt_k, the
  control effort integral of the piecewise-constant commands, R from
  ``scoring.control``.
- ``min_clearance``: the smallest rover-disc clearance d(p) over the dense
  nominal substeps (m); negative means overlap with a nominal obstacle; inf
  with no obstacles (written as null in JSON).
- ``cvar_sum`` (m s) at ``cvar_alpha``: the closed-loop CVaR of the tracked
  ensemble, summed over the edges, at ``scoring``'s alpha and gains.
- ``collision_probability`` and ``collision_probability_worst``: the predicted
  probability that the tracked plan collides
  (riskplan.planning.collision_probability), when a tracking spread is given.
- ``plan_time_s``, ``duration_s``, ``knots``; a stage adds its own (AO-RRT's
  ``cost``, SCP's ``iterations``, ...) through ``extra``.
"""

from __future__ import annotations

import numpy as np

from riskplan import _core
from riskplan.planning.trajectory import Trajectory


def stage_metrics(problem: "_core.PlanningProblem", trajectory: Trajectory, scoring: "_core.AoRrtOptions",
                  plan_time_s: float, spread: "_core.TrackingSpread | None" = None, edge_cvar=None,
                  extra: dict | None = None) -> dict:
    """The metrics dict of one stage (module docstring). ``edge_cvar`` (K,): the edges' CVaR when the search
    computed them at ``scoring``'s alpha and gains (else the trajectory is scored by scorePath); ``extra``: the
    stage's own entries, added last."""
    t = trajectory
    m = _core.stage_metrics(problem, np.asarray(t.states, dtype=float), np.asarray(t.controls, dtype=float),
                            np.asarray(t.substeps, dtype=np.int32), np.asarray(t.durations, dtype=float),
                            np.ascontiguousarray(t.dense, dtype=float), scoring,
                            None if edge_cvar is None else np.asarray(edge_cvar, dtype=float), spread)
    metrics = {k: (int(v) if k == "knots" else float(v)) for k, v in m.items()}
    metrics["plan_time_s"] = float(plan_time_s)
    metrics.update(extra or {})
    return metrics
