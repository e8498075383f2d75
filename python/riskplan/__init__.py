"""riskplan: risk-aware kinodynamic motion planning for planetary rovers.

The uncertain obstacle space (RiskMap, RiskSDF) and the rover footprint check
live in the C++ core (`riskplan._core`); this package validates scenarios,
orchestrates and draws.
"""

from riskplan.errors import RiskplanError, ScenarioError
from riskplan.risk import cvar_kappa, trajectory_risk
from riskplan.scenario import Scenario, bundled_scenarios, load_scenario, scenario_from_dict

__version__ = "0.1.0"

__all__ = [
    "RiskplanError",
    "Scenario",
    "ScenarioError",
    "bundled_scenarios",
    "cvar_kappa",
    "load_scenario",
    "scenario_from_dict",
    "trajectory_risk",
]
