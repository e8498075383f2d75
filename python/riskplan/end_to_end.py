"""One call from a scenario to a refined trajectory: AO-RRT, then a refiner.

    result = riskplan.plan(riskplan.load_scenario("paper"), refiner="scp",
                           aorrt={"risk_weight": 50.0, "alpha": 0.01, "seed": 3})
    result.status        # "refined_scp", "aorrt_only", "fallback_aorrt", "no_solution", "cancelled"
    result.final.metrics # R_traj, control cost, min clearance, ... of the last good stage
    result.stages        # {"aorrt": AoRrtPlan, "scp": ScpResult}

A refined trajectory is kept only when it is a solution (:func:`accept_refined`):
the refiner's status is one it documents as a solution, its re-simulated
trajectory stays in the free space and ends in the goal region, and it
follows its optimised knots within ``ScpOptions.accept_deviation``.
Otherwise, or when the refiner raises, the AO-RRT trajectory is kept
(``status == "fallback_aorrt"``) with the reason in ``refiner_error``. The
CLI's ``riskplan plan`` is this function.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.errors import RiskplanError
from riskplan.planning import AoRrtPlan, plan_aorrt
from riskplan.planning.trajectory_io import trajectory_document
from riskplan.scenario.model import Scenario

if TYPE_CHECKING:  # the refiners import JAX; keep `riskplan --help` fast
    from riskplan.refine import ScpOptions

REFINERS = ("scp", "ipopt", "none")


@dataclass(frozen=True)
class PlanResult:
    """A frozen end-to-end result.

    status: "refined_scp" / "refined_ipopt" (the refiner ran; its own status,
    e.g. "converged" or "max_iterations", is ``stages[refiner].status``),
    "aorrt_only" (refiner "none"), "fallback_aorrt" (the refiner failed;
    see ``refiner_error``), "no_solution" or "cancelled" (AO-RRT found
    nothing). ``final_stage`` names the stage whose trajectory is the result
    ("" when there is none).
    """

    scenario: str
    status: str
    final_stage: str
    stages: MappingProxyType
    refiner: str
    refiner_error: str = ""
    options: dict = field(default_factory=dict, repr=False)

    @property
    def has_solution(self) -> bool:
        return bool(self.final_stage)

    @property
    def final(self):
        """The last good stage (AoRrtPlan or ScpResult); raises if there is none."""
        if not self.final_stage:
            raise RiskplanError(f"{self.scenario}: no trajectory ({self.status})")
        return self.stages[self.final_stage]

    @property
    def metrics(self) -> dict:
        return dict(self.final.metrics) if self.final_stage else {}

    def trajectory_document(self) -> dict:
        """The ``riskplan.trajectory/1`` document of the final stage (see planning.trajectory_io)."""
        docs = {}
        for name, stage in self.stages.items():
            d = {"status": stage.status, "metrics": dict(stage.metrics), "options": dict(stage.options)}
            if isinstance(stage, AoRrtPlan):
                d["stats"] = dict(stage.stats)
            docs[name] = d
        if self.refiner_error:
            docs[self.refiner] = {"status": "failed", "error": self.refiner_error, "metrics": {}}
        return trajectory_document(self.scenario, self.final, docs, self.status)


def scp_options(**overrides) -> "ScpOptions":
    from riskplan.refine import ScpOptions

    try:
        return ScpOptions(**overrides)
    except (ValueError, TypeError) as e:
        raise RiskplanError(str(e)) from None


def refine_plan(scenario: Scenario, plan: AoRrtPlan, refiner: str, model: RoverModelFile,
                conformal: ConformalSet, options: "ScpOptions"):
    """(refined result or None, failure note). Non-convergence is a status; an exception is a failure."""
    from riskplan.refine import refine_scp
    from riskplan.refine.ipopt_ref import refine_ipopt

    fn = {"scp": refine_scp, "ipopt": refine_ipopt}[refiner]
    try:
        result = fn(scenario, plan.states, plan.controls, plan.substeps, model, conformal, options)
    except (ArithmeticError, ValueError, RuntimeError, ImportError) as e:
        return None, f"{type(e).__name__}: {e}"
    problem = accept_refined(scenario, refiner, result, options)
    return (None, problem) if problem else (result, "")


def accept_refined(scenario: Scenario, refiner: str, result, options: "ScpOptions") -> str:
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


def _common_cvar_scale(scenario: Scenario, stage, first: AoRrtPlan, model, conformal) -> None:
    """Score a refined stage's closed-loop CVaR (``metrics["cvar_sum"]``) at the AO-RRT planner's alpha and gains,
    so every stage of one plan is on the scale its first stage reports (``metrics["cvar_alpha"]``)."""
    from riskplan import _core
    from riskplan.planning import aorrt_options, build_problem

    keys = ("alpha", "k_x", "k_y", "k_theta")
    scoring = aorrt_options(**{k: first.options[k] for k in keys})
    score = _core.score_path(build_problem(scenario, model, conformal), scoring, np.asarray(stage.controls),
                             np.asarray(stage.substeps, dtype=np.int32))
    stage.metrics["cvar_sum"] = float(score.cvar_sum)
    stage.metrics["cvar_alpha"] = float(scoring.alpha)


def plan(scenario: Scenario, refiner: str = "scp", model: RoverModelFile | None = None,
         conformal: ConformalSet | None = None, aorrt: dict | None = None,
         scp: ScpOptions | dict | None = None) -> PlanResult:
    """Plan ``scenario`` with AO-RRT (keyword overrides of AoRrtOptions in
    ``aorrt``), then refine with ``refiner`` ("scp", "ipopt" or "none";
    ``scp`` holds ScpOptions or their overrides, used by both refiners)."""
    if refiner not in REFINERS:
        raise RiskplanError(f"refiner: expected one of {', '.join(REFINERS)}, got {refiner!r}")
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    from riskplan.refine import ScpOptions

    sopts = scp if isinstance(scp, ScpOptions) else scp_options(**(scp or {}))
    first = plan_aorrt(scenario, model, conformal, **(aorrt or {}))
    stages = {"aorrt": first}
    options = {"aorrt": first.options, "refiner": refiner, "scp": sopts.to_dict()}
    if not first.has_solution:
        return PlanResult(scenario.name, first.status, "", MappingProxyType(stages), refiner, options=options)
    if refiner == "none":
        return PlanResult(scenario.name, "aorrt_only", "aorrt", MappingProxyType(stages), refiner, options=options)
    refined, note = refine_plan(scenario, first, refiner, model, conformal, sopts)
    if refined is None:
        return PlanResult(scenario.name, "fallback_aorrt", "aorrt", MappingProxyType(stages), refiner, note, options)
    stages[refiner] = refined
    _common_cvar_scale(scenario, refined, first, model, conformal)
    return PlanResult(scenario.name, f"refined_{refiner}", refiner, MappingProxyType(stages), refiner, options=options)
