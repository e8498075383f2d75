"""Refinement of the AO-RRT trajectory (paper, "SCP Implementation"): the
sequential convex program with Clarabel, and an Ipopt reference on the same
nonlinear problem. Both take :class:`RefineOptions` and return a
``RefineResult``.

The solvers import JAX; they are loaded on first use, so that options (and a
plan with ``refiner="none"``) do not pay for JAX.
"""

from riskplan.refine.options import RefineOptions

# The statuses each refiner documents as a solution (riskplan.plan keeps only those): SCP's accepted iterates
# never increase J, so its last one is a solution whether it converged or ran out of iterations; a collapsed
# trust region or a failed subproblem is not. Ipopt: converged, or feasible when it stopped at its cap.
SOLUTION_STATUSES = {"scp": ("converged", "max_iterations"), "ipopt": ("converged", "feasible_max_iterations")}

__all__ = ["SOLUTION_STATUSES", "RefineOptions", "RefineResult", "refine_ipopt", "refine_scp"]


def __getattr__(name):
    if name in ("RefineResult", "refine_scp"):
        from riskplan.refine import scp

        return getattr(scp, name)
    if name == "refine_ipopt":
        from riskplan.refine import ipopt_ref

        return ipopt_ref.refine_ipopt
    raise AttributeError(f"module 'riskplan.refine' has no attribute {name!r}")
