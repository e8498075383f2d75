"""From a scenario, a model file and a conformal set to the C++ PlanningProblem."""

from __future__ import annotations

import numpy as np

from riskplan import _core
from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.scenario.model import Scenario


def build_problem(scenario: Scenario, model: RoverModelFile | None = None,
                  conformal: ConformalSet | None = None) -> "_core.PlanningProblem":
    """The planning problem; defaults to the bundled model and its conformal set M."""
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    heading = scenario.goal_tolerance_heading if scenario.goal_tolerance_heading is not None else 0.0
    return _core.PlanningProblem(
        model.rover_model(), scenario.field, scenario.workspace, scenario.start, scenario.goal,
        scenario.goal_tolerance_position, heading, np.ascontiguousarray(np.asarray(conformal.grid).T),
    )
