"""riskplan: risk-aware kinodynamic motion planning for planetary rovers.

The uncertain obstacle space, the rover model's ensemble rollouts and
risk-aware AO-RRT live in the C++ core (`riskplan._core`); this package
validates scenarios, learns the residual and its conformal set, refines with
SCP (`riskplan.refine`), perceives, orchestrates and draws.

    import riskplan
    plan = riskplan.plan_aorrt(riskplan.load_scenario("paper"), time_limit=2.0, seed=1)
    result = riskplan.plan(riskplan.load_scenario("paper"), refiner="scp",
                           aorrt={"risk_weight": 50.0, "alpha": 0.01, "seed": 1})
    mission = riskplan.drive(riskplan.load_scenario("paper"), seed=1)   # riskplan.driving

The names below are loaded on first use (``_EXPORTS`` says from where), so
that importing one submodule, or ``riskplan`` itself, does not import the
planners, the refiners or JAX.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# public name -> the module that defines it (tests/python/test_layers.py reads this table)
_EXPORTS = {
    "RiskplanError": "riskplan.errors",
    "ScenarioError": "riskplan.errors",
    "Scenario": "riskplan.scenario",
    "bundled_scenarios": "riskplan.scenario",
    "load_scenario": "riskplan.scenario",
    "scenario_from_dict": "riskplan.scenario",
    "cvar_kappa": "riskplan.risk",
    "trajectory_risk": "riskplan.risk",
    "plan_aorrt": "riskplan.planning",
    "PlanResult": "riskplan.end_to_end",
    "plan": "riskplan.end_to_end",
    "DriveOptions": "riskplan.driving.options",
    "DriveResult": "riskplan.driving.result",
    "drive": "riskplan.driving.loop",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # later reads skip this hook
        return value
    raise AttributeError(f"module 'riskplan' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
