"""Evaluation beyond the planner's own model: Monte Carlo validation of plans
on the ground-truth slip simulator with uncertain obstacle boundaries."""

from riskplan.evaluation.montecarlo import MonteCarloResult, monte_carlo, wilson_interval

__all__ = ["MonteCarloResult", "monte_carlo", "wilson_interval"]
