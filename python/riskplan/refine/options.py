"""SCP options: weights of the paper's objective (eq. 7), constraint data and
the trust-region rule, with documented defaults and units."""

from __future__ import annotations

from dataclasses import asdict, dataclass

from riskplan import _core
from riskplan.planning.control import DEFAULT_CONTROL

CURVATURES = ("none", "bfgs")  # ScpOptions.curvature


@dataclass(frozen=True)
class ScpOptions:
    """Options of the SCP refinement. Costs are unitless; units of the data in comments.

    The effort term is sum_k ||u_k||^2_{R dt_k} with R = diag(effort_weight_v,
    effort_weight_omega): the same integral of u^T R u dt as AO-RRT's effort
    and the reported control cost.
    """

    w_u: float = 1.0                 # effort weight
    w_risk: float = 10.0             # CVaR epigraph weight
    w_term: float = 100.0            # terminal l1 slack weight
    w_nu: float = 100.0              # defect (virtual control) l1 weight (1000 made second-order defects stall the trust region)
    w_sdf: float = 100.0             # SDF buffer l1 weight
    w_arc: float = 0.1               # arc-length weight, 1/m^2
    effort_weight_v: float = DEFAULT_CONTROL.effort_weight_v          # R_v, s/m^2
    effort_weight_omega: float = DEFAULT_CONTROL.effort_weight_omega  # R_omega, s/rad^2
    alpha: float = 0.1               # CVaR tail probability
    beta: float = 50.0               # log-sum-exp sharpness of R_{k,m} (eq. 6)
    d_safe: float = _core.DEFAULT_CLEARANCE_MARGIN  # required clearance of the rover disc on the true SDF, m
                                     # (AO-RRT's hard clearance_margin too: one definition)
    trust_x: tuple = (0.3, 0.3, 0.3, 0.1, 0.3)  # state trust radius at trust scale 1 (m, m, rad, m/s, rad/s)
    trust_u: tuple = (0.1, 0.3)      # control trust radius at trust scale 1 (m/s, rad/s)
    trust_scale_initial: float = 1.0  # the trust region's scale at the first iteration
    trust_scale_min: float = 1e-3    # stop when the trust scale falls below this
    trust_scale_max: float = 4.0
    rho0: float = 0.0                # reject a step when actual/predicted < rho0
    rho1: float = 0.1                # accept and shrink below rho1
    rho2: float = 0.5                # accept and grow at or above rho2
    shrink: float = 2.0              # trust scale divided by this on shrink
    grow: float = 2.0                # and multiplied by this on growth
    curvature: str = "none"          # "none": the paper's subproblem (eqs. 7-8) as written; "bfgs" adds
                                     # 1/2 dz' H_k dz per edge over (x_k, u_k), H_k a damped block-BFGS model of the
                                     # Lagrangian's dynamics, CVaR and SDF curvature (refine/curvature.py): 28
                                     # iterations against 46, but 11-15 s more compilation in a fresh process
    curvature_refresh: int = 10      # "bfgs": exact Hessian blocks again every this many iterations (0: only at the
                                     # start and after a reset); 10 reached Ipopt's J within 1% on 20 of 20 benchmark
                                     # starts, 17 of 20 with 0, at the same median iteration count (docs/scp.md)
    max_iterations: int = 60
    tol: float = 1e-5                # converged when predicted reduction <= tol * max(1, |J|) ...
    defect_tol: float = 1e-6         # ... and the max true defect of the iterate is below this
    progress_tol: float = 3e-4       # or: 3 accepted steps in a row each improve J by < progress_tol * |J| (stalled)
    k_x: float = DEFAULT_CONTROL.k_x  # Kanayama gains of the tracked ensemble (as AO-RRT's, one definition:
    k_y: float = DEFAULT_CONTROL.k_y  # riskplan._core.ControlOptions)
    k_theta: float = DEFAULT_CONTROL.k_theta
    solver_method: str = "qdldl"     # Clarabel direct_solve_method
    solver_tolerance: float = 1e-6   # Clarabel tol_gap_abs/rel and tol_feas (its default 1e-8 costs 2-3 more
                                     # interior-point iterations; J moves by < 1e-6 relative, benchmarks/README.md)
    solver_refinement: bool = False  # Clarabel's iterative refinement of each KKT solve: off takes 35-42% off the
                                     # solve at the same interior-point iterations, objective within 3e-7 relative
                                     # (benchmarks/README.md); a subproblem that fails without it is solved again with it
    accept_deviation: float = 0.02  # riskplan.plan keeps a refined plan only if its re-simulated knots stay this
                                    # close to the optimised ones (inf-norm over x, y (m), theta (rad), v (m/s),
                                    # omega (rad/s)); a larger drift means the optimised plan was not dynamic
    progress: bool = True

    def __post_init__(self):
        for f in ("w_u", "w_risk", "w_term", "w_nu", "w_sdf", "w_arc", "d_safe", "effort_weight_v", "effort_weight_omega"):
            if not getattr(self, f) >= 0:
                raise ValueError(f"ScpOptions.{f} must be >= 0, got {getattr(self, f)}")
        if not 0 < self.alpha <= 1:
            raise ValueError(f"ScpOptions.alpha must be in (0, 1], got {self.alpha}")
        if not self.beta > 0:
            raise ValueError(f"ScpOptions.beta must be > 0, got {self.beta}")
        if len(self.trust_x) != 5 or len(self.trust_u) != 2:
            raise ValueError("ScpOptions.trust_x needs 5 values and trust_u 2")
        if not (0 < self.trust_scale_min <= self.trust_scale_initial <= self.trust_scale_max):
            raise ValueError("ScpOptions: need 0 < trust_scale_min <= trust_scale_initial <= trust_scale_max")
        if not 0 < self.solver_tolerance < 1:
            raise ValueError(f"ScpOptions.solver_tolerance must be in (0, 1), got {self.solver_tolerance}")
        if not self.accept_deviation >= 0:
            raise ValueError(f"ScpOptions.accept_deviation must be >= 0, got {self.accept_deviation}")
        if self.curvature not in CURVATURES:
            raise ValueError(f"ScpOptions.curvature must be one of {CURVATURES}, got {self.curvature!r}")
        if not (isinstance(self.curvature_refresh, int) and self.curvature_refresh >= 0):
            raise ValueError(f"ScpOptions.curvature_refresh must be an integer >= 0, got {self.curvature_refresh!r}")
        if not self.max_iterations >= 1:
            raise ValueError("ScpOptions.max_iterations must be >= 1")

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}
