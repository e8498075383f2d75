"""Refinement of the AO-RRT trajectory (paper, "SCP Implementation"): the
sequential convex program with Clarabel, and an Ipopt reference."""

from riskplan.refine.options import ScpOptions
from riskplan.refine.scp import ScpResult, refine_scp

__all__ = ["ScpOptions", "ScpResult", "refine_scp"]
