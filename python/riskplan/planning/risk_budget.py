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

**In the search** (AoRrtOptions.risk_budget, ``--chance-constraint``): AO-RRT may prune every branch whose
nominal boundary risk already exceeds the budget (riskplan C++ ``planning/chance.hpp``), a lower bound of the
prediction, so no route through such a branch can meet the budget. Off by default: on 30 plans of 10 maps it
found fewer plans within the budget than the unpruned search (docs/aorrt.md).
"""

from __future__ import annotations

import math

from riskplan import _core
from riskplan.errors import RiskplanError

#: the default risk budget (module docstring); one definition, the C++ core's (planning/chance.hpp), which the
#: on-board riskplan_plan --risk-budget uses too
DEFAULT_RISK_BUDGET = _core.DEFAULT_RISK_BUDGET


def checked_budget(budget, where: str = "risk_budget") -> float:
    """``budget`` as a float in (0, 1], or a RiskplanError naming ``where``."""
    try:
        b = float(budget)
    except (TypeError, ValueError):
        raise RiskplanError(f"{where}: expected a probability in (0, 1], got {budget!r}") from None
    if not (math.isfinite(b) and 0.0 < b <= 1.0):
        raise RiskplanError(f"{where}: expected a probability in (0, 1], got {budget!r}")
    return b


def within_budget(probability: float, budget: float) -> bool:
    """Whether a predicted collision probability meets the budget (<=)."""
    return float(probability) <= float(budget)


__all__ = ["DEFAULT_RISK_BUDGET", "checked_budget", "within_budget"]
