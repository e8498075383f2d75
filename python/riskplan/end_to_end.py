"""One call from a scenario to a refined trajectory: AO-RRT, then a refiner.

    result = riskplan.plan(riskplan.load_scenario("paper"), refiner="scp",
                           aorrt={"risk_weight": 50.0, "alpha": 0.01, "seed": 3})
    result.status        # "refined_scp", "aorrt_only", "fallback_aorrt", "over_risk_budget", "no_solution", ...
    result.final.metrics # R_traj, control cost, min clearance, ... of the last good stage
    result.stages        # {"aorrt": AoRrtPlan, "scp": RefineResult}

The scenario's C++ planning problem is built once and passed to every stage,
and each stage's result is built once, its metrics on the scale of the AO-RRT
stage (riskplan.planning.metrics).

A refined trajectory is kept only when it is a solution (riskplan.refine.stage.accept_refined):
the refiner's status is one it documents as a solution, its re-simulated
trajectory stays in the free space and ends in the goal region, and it
follows its optimised knots within ``RefineOptions.accept_deviation``.
Otherwise, or when the refiner raises, the AO-RRT trajectory is kept
(``status == "fallback_aorrt"``) with the reason in ``refiner_error``; so it
is when the refined plan's predicted collision probability exceeds the risk
budget and the AO-RRT plan's does not.

The risk budget (riskplan.planning.risk_budget, default 0.01): a final plan
whose ``collision_probability`` exceeds it is returned for inspection with
status ``over_risk_budget`` (``result.within_budget`` False). With
``chance_constraint``, AO-RRT prunes every branch whose nominal boundary risk
already exceeds the budget. The CLI's ``riskplan plan`` is this function.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING

from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.errors import RiskplanError
from riskplan.planning import AoRrtPlan, build_problem, plan_aorrt
from riskplan.planning.risk_budget import DEFAULT_RISK_BUDGET, budget_verdict, checked_budget, within_budget
from riskplan.planning.trajectory_io import trajectory_document
from riskplan.refine.options import RefineOptions
from riskplan.refine.stage import refine_options, refine_plan
from riskplan.scenario.model import Scenario

if TYPE_CHECKING:  # the refiners import JAX; keep `riskplan --help` fast
    from riskplan.refine.scp import RefineResult

REFINERS = ("scp", "ipopt", "none")


@dataclass(frozen=True)
class PlanResult:
    """A frozen end-to-end result.

    status: "refined_scp" / "refined_ipopt" (the refiner ran; its own status,
    e.g. "converged" or "max_iterations", is ``stages[refiner].status``),
    "aorrt_only" (refiner "none"), "fallback_aorrt" (the refiner failed, or
    its plan alone broke the risk budget; see ``refiner_error``),
    "over_risk_budget" (the final plan's predicted collision probability
    exceeds ``risk_budget``; the plan is there to inspect), "no_solution" or
    "cancelled" (AO-RRT found nothing). ``final_stage`` names the stage whose
    trajectory is the result ("" when there is none).
    """

    scenario: str
    status: str
    final_stage: str
    stages: MappingProxyType
    refiner: str
    refiner_error: str = ""
    options: dict = field(default_factory=dict, repr=False)
    risk_budget: float = DEFAULT_RISK_BUDGET

    @property
    def has_solution(self) -> bool:
        return bool(self.final_stage)

    @property
    def within_budget(self) -> bool:
        """Whether there is a final plan and its predicted collision probability meets the risk budget."""
        return self.has_solution and within_budget(self.final.metrics["collision_probability"], self.risk_budget)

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


def plan(scenario: Scenario, refiner: str = "scp", model: RoverModelFile | None = None,
         conformal: ConformalSet | None = None, aorrt: dict | None = None,
         refine: RefineOptions | dict | None = None, risk_budget: float = DEFAULT_RISK_BUDGET,
         chance_constraint: bool = False) -> PlanResult:
    """Plan ``scenario`` with AO-RRT (keyword overrides of AoRrtOptions in ``aorrt``), then refine with
    ``refiner`` ("scp", "ipopt" or "none"; ``refine`` holds RefineOptions or their nested overrides, used by
    both refiners); the final plan held to ``risk_budget`` (module docstring), and with ``chance_constraint``
    AO-RRT's search too."""
    if refiner not in REFINERS:
        raise RiskplanError(f"refiner: expected one of {', '.join(REFINERS)}, got {refiner!r}")
    budget = checked_budget(risk_budget)
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    ropts = refine_options(refine)
    problem = build_problem(scenario, model, conformal)
    overrides = dict(aorrt or {})
    if chance_constraint:
        overrides.setdefault("chance_bound", budget)
    first = plan_aorrt(scenario, model, conformal, problem=problem, **overrides)
    stages = {"aorrt": first}
    options = {"aorrt": first.options, "refiner": refiner, "refine": ropts.to_dict(), "risk_budget": budget,
               "chance_constraint": bool(chance_constraint)}

    def result(status, final_stage, error=""):
        if final_stage:  # the one verdict (C++ planning::budgetVerdict): over_risk_budget when over
            status = budget_verdict(status, True, stages[final_stage].metrics["collision_probability"],
                                    budget)["status"]
        return PlanResult(scenario.name, status, final_stage, MappingProxyType(stages), refiner, error, options,
                          budget)

    if not first.has_solution:
        return result(first.status, "")
    if refiner == "none":
        return result("aorrt_only", "aorrt")
    refined, note = refine_plan(scenario, first, refiner, model, conformal, ropts, problem)
    if refined is None:
        return result("fallback_aorrt", "aorrt", note)
    stages[refiner] = refined
    p_refined, p_first = refined.metrics["collision_probability"], first.metrics["collision_probability"]
    if not within_budget(p_refined, budget) and within_budget(p_first, budget):
        return result("fallback_aorrt", "aorrt", f"the refined plan's collision_probability {p_refined:.3g} exceeds "
                                                 f"the risk budget {budget:g}; the AO-RRT plan's {p_first:.3g} meets it")
    return result(f"refined_{refiner}", refiner)
