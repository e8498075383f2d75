"""One call from a scenario to a refined trajectory: AO-RRT, then a refiner.

    result = riskplan.plan(riskplan.load_scenario("paper"), refiner="scp",
                           aorrt={"risk_weight": 50.0, "alpha": 0.01, "seed": 3})
    result.status        # "refined_scp", "aorrt_only", "fallback_aorrt", "no_solution", "cancelled"
    result.final.metrics # R_traj, control cost, min clearance, ... of the last good stage
    result.stages        # {"aorrt": AoRrtPlan, "scp": RefineResult}

The scenario's C++ planning problem is built once and passed to every stage,
and each stage's result is built once, its metrics on the scale of the AO-RRT
stage (riskplan.planning.metrics).

A refined trajectory is kept only when it is a solution (:func:`accept_refined`):
the refiner's status is one it documents as a solution, its re-simulated
trajectory stays in the free space and ends in the goal region, and it
follows its optimised knots within ``RefineOptions.accept_deviation``.
Otherwise, or when the refiner raises, the AO-RRT trajectory is kept
(``status == "fallback_aorrt"``) with the reason in ``refiner_error``. The
CLI's ``riskplan plan`` is this function.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.errors import RiskplanError
from riskplan.planning import AoRrtPlan, aorrt_options, build_problem, plan_aorrt
from riskplan.planning.trajectory_io import trajectory_document
from riskplan.refine.options import RefineOptions
from riskplan.scenario.model import Scenario

if TYPE_CHECKING:  # the refiners import JAX; keep `riskplan --help` fast
    from riskplan.refine.scp import RefineResult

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
        """The last good stage (AoRrtPlan or RefineResult); raises if there is none."""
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


def refine_options(overrides: RefineOptions | dict | None = None) -> RefineOptions:
    """RefineOptions from an instance or nested overrides ({"objective": {"w_risk": 5}}); RiskplanError if bad."""
    if isinstance(overrides, RefineOptions):
        return overrides
    try:
        return RefineOptions.from_overrides(overrides)
    except (ValueError, TypeError) as e:
        raise RiskplanError(str(e)) from None


def refine_plan(scenario: Scenario, plan: AoRrtPlan, refiner: str, model: RoverModelFile,
                conformal: ConformalSet, options: RefineOptions, problem=None):
    """(refined result or None, failure note). Non-convergence is a status; an exception is a failure. The
    refined stage's metrics are on the scale of ``plan`` (its AO-RRT options)."""
    from riskplan.refine import refine_ipopt, refine_scp

    fn = {"scp": refine_scp, "ipopt": refine_ipopt}[refiner]
    scoring = aorrt_options(**plan.options)
    try:
        result = fn(scenario, plan.states, plan.controls, plan.substeps, model, conformal, options,
                    problem=problem, scoring=scoring)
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


def plan(scenario: Scenario, refiner: str = "scp", model: RoverModelFile | None = None,
         conformal: ConformalSet | None = None, aorrt: dict | None = None,
         refine: RefineOptions | dict | None = None) -> PlanResult:
    """Plan ``scenario`` with AO-RRT (keyword overrides of AoRrtOptions in ``aorrt``), then refine with
    ``refiner`` ("scp", "ipopt" or "none"; ``refine`` holds RefineOptions or their nested overrides, used by
    both refiners)."""
    if refiner not in REFINERS:
        raise RiskplanError(f"refiner: expected one of {', '.join(REFINERS)}, got {refiner!r}")
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    ropts = refine_options(refine)
    problem = build_problem(scenario, model, conformal)
    first = plan_aorrt(scenario, model, conformal, problem=problem, **(aorrt or {}))
    stages = {"aorrt": first}
    options = {"aorrt": first.options, "refiner": refiner, "refine": ropts.to_dict()}
    if not first.has_solution:
        return PlanResult(scenario.name, first.status, "", MappingProxyType(stages), refiner, options=options)
    if refiner == "none":
        return PlanResult(scenario.name, "aorrt_only", "aorrt", MappingProxyType(stages), refiner, options=options)
    refined, note = refine_plan(scenario, first, refiner, model, conformal, ropts, problem)
    if refined is None:
        return PlanResult(scenario.name, "fallback_aorrt", "aorrt", MappingProxyType(stages), refiner, note, options)
    stages[refiner] = refined
    return PlanResult(scenario.name, f"refined_{refiner}", refiner, MappingProxyType(stages), refiner, options=options)
