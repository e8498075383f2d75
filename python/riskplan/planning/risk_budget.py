"""The risk budget: the largest predicted collision probability a plan may have and still be driven.

    riskplan.plan(scenario, risk_budget=0.01).status   # "over_risk_budget" when the plan's prediction exceeds it
    riskplan plan SCENARIO --risk-budget 0.01          # exit 3 then, like no solution; the plan is written

The prediction is ``metrics["collision_probability"]`` (riskplan.planning.collision_probability), which
docs/validation.md holds against the Monte Carlo. A plan over the budget is written for inspection, but its
status says ``over_risk_budget`` (nav2's NO_VALID_PATH, riskplan.ros.nav2), and the drive loop
(riskplan.drive) never drives one.

**The default, 0.01.** One chance in a hundred that the rover disc touches a rock on the way, under the
obstacle model the plan was made on. Why this number:

- it is the CVaR tail the planners already guard (AoRrtOptions.alpha = 0.01): a plan the budget accepts keeps
  the same one-in-a-hundred tail the search was asked to;
- the bundled plans sit far below it (the demo's SCP plan predicts about 7e-5), and a plan near it passes a
  sigma-scale obstacle at about 2.3 sigma, the clearance a rover team asks of a route it has looked at;
- the prediction is calibrated to the Monte Carlo within max(0.02, 25%) on most plans (docs/validation.md), so
  a budget much below 0.01 would be judged mostly on plans whose predictions the Monte Carlo cannot tell apart
  in a practical number of runs; the rare-event validation (``--validate N --rare``) is how to check one.

A "collision" is contact with the rover's bounding disc under boundaries drawn from their sigma: conservative
for a rover whose wheels may roll over a small rock, which is why 1% rather than, say, 1e-4 per plan.

**In the search** (AoRrtOptions.chance_bound, ``--chance-constraint``; a name of its own, as it is a pruning bound, not the acceptance bound): AO-RRT may prune every branch whose
nominal boundary risk already exceeds the budget (riskplan C++ ``planning/chance.hpp``), a lower bound of the
prediction, so no route through such a branch can meet the budget. Off by default: on 30 plans of 10 maps it
found fewer plans within the budget than the unpruned search (docs/aorrt.md).
"""

from __future__ import annotations


from riskplan import _core
from riskplan.errors import RiskplanError

#: the default risk budget (module docstring); one definition, the C++ core's (planning/risk_budget.hpp), which
#: the on-board riskplan_plan --risk-budget and its service use too
DEFAULT_RISK_BUDGET = _core.DEFAULT_RISK_BUDGET


def checked_budget(budget, where: str = "risk_budget") -> float:
    """``budget`` as a float in (0, 1], or a RiskplanError naming ``where`` (the C++ check,
    planning::checkedRiskBudget, the one check of a budget's domain)."""
    try:
        b = float(budget)
    except (TypeError, ValueError):
        raise RiskplanError(f"{where}: expected a probability in (0, 1], got {budget!r}") from None
    try:
        return float(_core.checked_risk_budget(b, where))
    except ValueError as e:
        raise RiskplanError(str(e)) from None


def budget_verdict(status: str, has_solution: bool, probability: float, budget: float,
                   timed_out: bool = False) -> dict:
    """The risk budget's verdict on a plan, the one decision every entry point takes (C++
    planning::budgetVerdict): {"within", "over", "status" (the planner's, or "over_risk_budget" when over),
    "nav2_error_code", "nav2_error"}."""
    return _core.budget_verdict(str(status), bool(has_solution), float(probability), float(budget), bool(timed_out))


def within_budget(probability: float, budget: float) -> bool:
    """Whether a plan's predicted collision probability meets the budget (<=; :func:`budget_verdict`)."""
    return budget_verdict("solved", True, probability, budget)["within"]


__all__ = ["DEFAULT_RISK_BUDGET", "budget_verdict", "checked_budget", "within_budget"]
