"""Refinement of the AO-RRT trajectory (paper, "SCP Implementation"): the
sequential convex program with Clarabel, and an Ipopt reference.

The solvers import JAX; they are loaded on first use, so that options (and a
plan with ``refiner="none"``) do not pay for JAX.
"""

from riskplan.refine.options import ScpOptions

__all__ = ["ScpOptions", "ScpResult", "refine_scp"]


def __getattr__(name):
    if name in ("ScpResult", "refine_scp"):
        from riskplan.refine import scp

        return getattr(scp, name)
    raise AttributeError(f"module 'riskplan.refine' has no attribute {name!r}")
