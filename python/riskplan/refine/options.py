"""Options of the refinement after AO-RRT (SCP, and the Ipopt reference on the
same nonlinear problem), split by job, each a table (riskplan.option_table):

- ``objective`` (:class:`ObjectiveWeights`): the weights of the paper's objective (eq. 7), the CVaR's tail
  probability, the log-sum-exp sharpness of R_{k,m} (eq. 6) and the required clearance (eq. 8c);
- ``control``: the tracking gains and effort weights, ``riskplan._core.ControlOptions`` (their one
  definition, which AO-RRT's options nest too);
- ``trust`` (:class:`TrustRegion`): SCvx's trust-region rule;
- ``stop`` (:class:`Convergence`): when the loop ends;
- ``step`` (:class:`StepModel`): the paper's subproblem with a block quasi-Newton curvature term ("bfgs", the
  default since issue #31) or exactly as written (eqs. 7-8: "none");
- ``solver`` (:class:`ClarabelSettings`): the convex solver's settings;
- ``accept_deviation``: how far the re-simulated plan may drift from the optimised knots for
  ``riskplan.plan`` to keep it; ``progress``: a progress bar.

``RefineOptions.from_overrides({"objective": {"w_risk": 5.0}, "stop": {"max_iterations": 20}})`` builds one
from nested overrides, as ``riskplan.plan(..., refine=...)`` and the experiments take them.
"""

from __future__ import annotations

from dataclasses import dataclass

from riskplan import _core
from riskplan.option_table import OptionTable, from_overrides, option

CURVATURES = ("none", "bfgs")  # StepModel.curvature


@dataclass(frozen=True)
class ObjectiveWeights(OptionTable):
    """The paper's objective (eq. 7): effort + CVaR epigraph + terminal, defect and SDF slacks + arc length.
    Costs are unitless; the effort term is sum_k ||u_k||^2_{R dt_k}, R from ``RefineOptions.control``."""

    w_u: float = option(1.0, "[0, inf)", "-", "effort weight")
    w_risk: float = option(10.0, "[0, inf)", "-", "CVaR epigraph weight")
    w_term: float = option(100.0, "[0, inf)", "-", "terminal l1 slack weight")
    w_nu: float = option(100.0, "[0, inf)", "-", "defect (virtual control) l1 weight (1000 made second-order "
                                                 "defects stall the trust region)")
    w_sdf: float = option(100.0, "[0, inf)", "-", "SDF buffer l1 weight")
    w_arc: float = option(0.1, "[0, inf)", "1/m^2", "arc-length weight")
    alpha: float = option(0.1, "(0, 1)", "-", "CVaR tail probability of the objective")
    beta: float = option(50.0, "(0, inf)", "-", "log-sum-exp sharpness of R_{k,m} (eq. 6)")
    d_safe: float = option(_core.DEFAULT_CLEARANCE_MARGIN, "[0, inf)", "m",
                           "required clearance of the rover disc on the true SDF (AO-RRT's hard clearance_margin "
                           "too: one definition)")


@dataclass(frozen=True)
class TrustRegion(OptionTable):
    """SCvx's rule: rho = actual / predicted reduction; rho < rho0 rejects and shrinks, rho < rho1 accepts and
    shrinks, rho >= rho2 accepts and grows. The box |x - xbar| <= scale radius_x, |u - ubar| <= scale radius_u."""

    radius_x: tuple = option((0.3, 0.3, 0.3, 0.1, 0.3), "(0, inf)", "m, m, rad, m/s, rad/s",
                             "state trust radius at scale 1", length=5)
    radius_u: tuple = option((0.1, 0.3), "(0, inf)", "m/s, rad/s", "control trust radius at scale 1", length=2)
    scale_initial: float = option(1.0, "(0, inf)", "-", "the trust region's scale at the first iteration")
    scale_min: float = option(1e-3, "(0, inf)", "-", "stop when the scale falls below this")
    scale_max: float = option(4.0, "(0, inf)", "-", "largest scale")
    rho0: float = option(0.0, "[-inf, 1]", "-", "reject a step when actual/predicted < rho0")
    rho1: float = option(0.1, "[-inf, 1]", "-", "accept and shrink below rho1")
    rho2: float = option(0.5, "[-inf, inf)", "-", "accept and grow at or above rho2")
    shrink: float = option(2.0, "(1, inf)", "-", "scale divided by this on shrink")
    grow: float = option(2.0, "[1, inf)", "-", "and multiplied by this on growth")

    def cross_checks(self):
        problems = []
        if not self.scale_min <= self.scale_initial <= self.scale_max:
            problems.append("need scale_min <= scale_initial <= scale_max, got "
                            f"{self.scale_min}, {self.scale_initial}, {self.scale_max}")
        if not self.rho0 <= self.rho1 <= self.rho2:
            problems.append(f"need rho0 <= rho1 <= rho2, got {self.rho0}, {self.rho1}, {self.rho2}")
        return problems


@dataclass(frozen=True)
class Convergence(OptionTable):
    """Converged when the predicted reduction is <= tol max(1, |J|), or three accepted steps in a row each improve
    J by < progress_tol |J|, and in both cases the iterate's true max defect is <= defect_tol."""

    max_iterations: int = option(60, "[1, 100000]", "-", "iteration cap")
    tol: float = option(1e-5, "(0, inf)", "-", "relative predicted reduction at convergence")
    defect_tol: float = option(1e-6, "(0, inf)", "-", "largest true defect of a converged iterate (inf-norm)")
    progress_tol: float = option(3e-4, "[0, inf)", "-", "relative improvement below which an accepted step stalls")


@dataclass(frozen=True)
class StepModel(OptionTable):
    """The step's model of the problem. "bfgs" (the default): the paper's subproblem plus 1/2 dz' H_k dz per edge
    over (x_k, u_k), H_k a damped block-BFGS model of the Lagrangian's dynamics, CVaR and SDF curvature
    (refine/curvature.py), exact every ``curvature_refresh`` iterations: fewer iterations to a J as low or lower
    (docs/scp.md). "none": the paper's subproblem (eqs. 7-8) exactly as written."""

    curvature: str = option("bfgs", "", "-", "'bfgs' (default: the paper's subproblem with a curvature term, fewer "
                                             "iterations, docs/scp.md) or 'none' (the paper's subproblem as written)")
    curvature_refresh: int = option(10, "[0, 100000]", "-",
                                    "'bfgs': exact Hessian blocks again every this many iterations (0: only at the "
                                    "start and after a reset)")

    active_gradients: int = option(0, "[0, 1000]", "-",
                                   "risk gradients of each edge's this many riskiest disturbances only (R itself "
                                   "stays exact for every disturbance); 0, the default: all M. Measured at 2 on 12 "
                                   "starts: 40-55% less Jacobian time per iteration, but final J up to 14% higher "
                                   "and more iterations (docs/scp.md), so not the default")

    def cross_checks(self):
        return [] if self.curvature in CURVATURES else [
            f"curvature must be one of {CURVATURES}, got {self.curvature!r}"]


@dataclass(frozen=True)
class ClarabelSettings(OptionTable):
    """The convex solver (Clarabel) of each subproblem."""

    method: str = option("qdldl", "", "-", "Clarabel direct_solve_method")
    tolerance: float = option(1e-6, "(0, 1)", "-", "tol_gap_abs/rel and tol_feas (the default 1e-8 costs 2-3 more "
                                                  "interior-point iterations; J moves by < 1e-6 relative)")
    refinement: bool = option(False, "", "-", "iterative refinement of each KKT solve (off takes 35-42% off the "
                                              "solve; a subproblem that fails without it is solved again with it)")


@dataclass(frozen=True)
class RefineOptions(OptionTable):
    """Options of a refinement (``refine_scp``, ``refine_ipopt``); see the module docstring."""

    objective: ObjectiveWeights = option(default_factory=ObjectiveWeights, doc="the objective's weights (eq. 7)")
    control: _core.ControlOptions = option(default_factory=_core.ControlOptions,
                                           doc="gains of the tracked ensemble and effort weights (as AO-RRT's)")
    trust: TrustRegion = option(default_factory=TrustRegion, doc="trust-region rule")
    stop: Convergence = option(default_factory=Convergence, doc="when the loop ends")
    step: StepModel = option(default_factory=StepModel, doc="curvature of the step")
    solver: ClarabelSettings = option(default_factory=ClarabelSettings, doc="convex solver settings")
    accept_deviation: float = option(0.02, "[0, inf)", "m, rad, m/s, rad/s",
                                     "riskplan.plan keeps a refined plan only if its re-simulated knots stay this "
                                     "close to the optimised ones (inf-norm); a larger drift means the optimised plan "
                                     "was not dynamic")
    progress: bool = option(True, "", "-", "a progress bar on a terminal")

    @classmethod
    def from_overrides(cls, overrides: dict | None = None) -> "RefineOptions":
        """From nested overrides, e.g. {"objective": {"w_risk": 5.0}, "progress": False} (ValueError on an
        unknown key)."""
        return from_overrides(cls, overrides, "refine options")

    def replace(self, **changes) -> "RefineOptions":
        """A copy with top-level fields or nested overrides changed ({"stop": {"max_iterations": 5}})."""
        merged = _merge(self.to_dict(), changes)
        return from_overrides(type(self), merged, "refine options")


def _merge(base: dict, changes: dict) -> dict:
    out = dict(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out
