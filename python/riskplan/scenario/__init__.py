"""Scenarios: the validated, immutable description of a planning problem."""

from riskplan.scenario.model import CircleObstacle, PolygonObstacle, Scenario
from riskplan.scenario.loader import bundled_scenarios, load_scenario, scenario_from_dict

__all__ = [
    "CircleObstacle",
    "PolygonObstacle",
    "Scenario",
    "bundled_scenarios",
    "load_scenario",
    "scenario_from_dict",
]
