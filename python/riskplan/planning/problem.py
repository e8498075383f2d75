"""From a scenario, a model file and a conformal set to the C++ PlanningProblem (unseen space an obstacle or a
price: UNKNOWN_MODES)."""

from __future__ import annotations

import numpy as np

from riskplan import _core
from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.scenario.model import Scenario


#: How a problem holds the scenario's obstacles of kind unknown: "obstacle" (kept out as if solid: a plan of a
#: scenario) or "priced" (AO-RRT charges AoRrtOptions.unknown_cost_per_m per metre of route in them, and the
#: risk, the chance constraint and the collision probability count only the seen rocks: a drive).
UNKNOWN_MODES = ("obstacle", "priced")


def build_problem(scenario: Scenario, model: RoverModelFile | None = None,
                  conformal: ConformalSet | None = None, unknown: str = "obstacle") -> "_core.PlanningProblem":
    """The planning problem; defaults to the bundled model and its conformal set M; ``unknown`` (UNKNOWN_MODES)
    how unseen space counts."""
    if unknown not in UNKNOWN_MODES:
        raise ValueError(f"build_problem: unknown must be one of {', '.join(UNKNOWN_MODES)}, got {unknown!r}")
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    heading = scenario.goal_tolerance_heading if scenario.goal_tolerance_heading is not None else 0.0
    priced = unknown == "priced"
    return _core.PlanningProblem(
        model.rover_model(), scenario.seen.field if priced else scenario.field, scenario.workspace, scenario.start,
        scenario.goal, scenario.goal_tolerance_position, heading, np.ascontiguousarray(np.asarray(conformal.grid).T),
        unknown=scenario.unknown_shapes if priced else [],
    )
