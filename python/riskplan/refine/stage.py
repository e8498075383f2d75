"""A refinement as a stage of a plan: the refiner run on an AO-RRT plan, and the rule that keeps its result.

    refined, note = refine_plan(scenario, aorrt_plan, "scp", model, conformal, refine_options())

A refined trajectory is kept only when it is a solution (:func:`accept_refined`): the refiner's status is one it
documents as a solution, its re-simulated trajectory stays in the free space and ends in the goal region, and it
follows its optimised knots within ``RefineOptions.accept_deviation``. riskplan.plan and the drive's planner
(riskplan.driving.planners) refine through this one module.
"""

from __future__ import annotations

from riskplan.dynamics import ConformalSet, RoverModelFile
from riskplan.errors import RiskplanError
from riskplan.planning import AoRrtPlan, aorrt_options
from riskplan.refine.options import RefineOptions
from riskplan.scenario.model import Scenario


def refine_options(overrides: RefineOptions | dict | None = None) -> RefineOptions:
    """RefineOptions from an instance or nested overrides ({"objective": {"w_risk": 5}}); RiskplanError if bad."""
    if isinstance(overrides, RefineOptions):
        return overrides
    try:
        return RefineOptions.from_overrides(overrides)
    except (ValueError, TypeError) as e:
        raise RiskplanError(str(e)) from None


def refine_plan(scenario: Scenario, plan: AoRrtPlan, refiner: str, model: RoverModelFile,
                conformal: ConformalSet, options: RefineOptions, problem=None, warm=None, advance: float = 0.0):
    """(refined result or None, failure note). Non-convergence is a status; an exception is a failure. The
    refined stage's metrics are on the scale of ``plan`` (its AO-RRT options). ``warm``, ``advance``: the SCP's
    warm start from a previous refinement (riskplan.refine.refine_scp)."""
    from riskplan.refine import refine_ipopt, refine_scp

    fn = {"scp": refine_scp, "ipopt": refine_ipopt}[refiner]
    scoring = aorrt_options(**plan.options)
    more = {"warm": warm, "advance": advance} if refiner == "scp" and warm is not None else {}
    try:
        result = fn(scenario, plan.states, plan.controls, plan.substeps, model, conformal, options,
                    problem=problem, scoring=scoring, **more)
    except (ArithmeticError, ValueError, RuntimeError, ImportError) as e:
        return None, f"{type(e).__name__}: {e}"
    problem_text = accept_refined(scenario, refiner, result, options)
    return (None, problem_text) if problem_text else (result, "")


def accept_refined(scenario: Scenario, refiner: str, result, options: RefineOptions) -> str:
    """Why a refined result is not a solution ("" when it is)."""
    from riskplan.refine import SOLUTION_STATUSES

    if result.status not in SOLUTION_STATUSES[refiner]:
        return (f"{refiner} ended with status {result.status!r}, not a solution "
                f"({', '.join(SOLUTION_STATUSES[refiner])})")
    if not scenario.is_valid(result.dense[:, 1:3]).all():
        return "the refined trajectory leaves the workspace or touches an obstacle"
    if not scenario.in_goal(result.states[-1]):
        return "the refined trajectory does not end in the goal region"
    deviation = float(result.metrics.get("resim_deviation", 0.0))
    if not deviation <= options.accept_deviation:
        return (f"the re-simulated trajectory drifts {deviation:.3g} from the optimised knots "
                f"(accept_deviation {options.accept_deviation:g})")
    return ""


__all__ = ["accept_refined", "refine_options", "refine_plan"]
