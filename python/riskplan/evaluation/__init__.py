"""Evaluation beyond the planner's own model: Monte Carlo validation of plans
on the ground-truth slip simulator with uncertain obstacle boundaries."""

from riskplan.evaluation.montecarlo import MonteCarloResult, monte_carlo, wilson_interval
from riskplan.evaluation.validation import validate_plan
from riskplan.evaluation.worlds import draw_displacements, realized_world

__all__ = ["MonteCarloResult", "draw_displacements", "monte_carlo", "realized_world", "validate_plan",
           "wilson_interval"]
