"""riskplan: risk-aware kinodynamic motion planning for planetary rovers.

The uncertain obstacle space, the rover model's ensemble rollouts and
risk-aware AO-RRT live in the C++ core (`riskplan._core`); this package
validates scenarios, learns the residual and its conformal set, refines with
SCP (`riskplan.refine`), perceives, orchestrates and draws.

    import riskplan
    plan = riskplan.plan_aorrt(riskplan.load_scenario("paper"), time_limit=2.0, seed=1)
    result = riskplan.plan(riskplan.load_scenario("paper"), refiner="scp",
                           aorrt={"risk_weight": 50.0, "alpha": 0.01, "seed": 1})
"""

from riskplan.errors import RiskplanError, ScenarioError
from riskplan.risk import cvar_kappa, trajectory_risk
from riskplan.scenario import Scenario, bundled_scenarios, load_scenario, scenario_from_dict
from riskplan.planning import plan_aorrt
from riskplan.end_to_end import PlanResult, plan

__version__ = "0.1.0"

__all__ = [
    "RiskplanError",
    "Scenario",
    "ScenarioError",
    "bundled_scenarios",
    "PlanResult",
    "cvar_kappa",
    "load_scenario",
    "plan",
    "plan_aorrt",
    "scenario_from_dict",
    "trajectory_risk",
]
