"""The paper experiment's planners and AO-RRT budget: one definition, which
the experiment, the risk-weight sweep and the CLI's defaults read."""

from riskplan import _core

RISK_NEUTRAL = {"risk_weight": 0.0}
RISK_AWARE = {"risk_weight": 50.0, "alpha": 0.01}
# an iteration budget, its time limit lifted by the one rule (C++ planning::setIterationBudget)
AORRT_BUDGET = {"max_iterations": 12000, "time_limit": _core.ITERATION_BUDGET_TIME_LIMIT}
