"""Planning: risk-aware AO-RRT (C++ core) and what a plan reports."""

from riskplan.planning.problem import build_problem
from riskplan.planning.aorrt import AoRrtPlan, aorrt_options, plan_aorrt

__all__ = ["AoRrtPlan", "aorrt_options", "build_problem", "plan_aorrt"]
