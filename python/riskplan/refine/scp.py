"""Sequential convex programming on the AO-RRT trajectory (paper, "SCP
Implementation"), with SCvx's trust-region rule.

Penalised nonlinear cost of a trajectory (x, u), the function every step must
not increase:

    J = w_u sum_k ||u_k||^2_{R dt_k} + w_risk sum_k CVaR_alpha(R_{k,1..M})
        + w_term ||x_K - x_goal||_1 + w_nu sum_k ||x_{k+1} - f_edge(x_k, u_k)||_1
        + w_sdf sum_k max(0, d_safe - h(p_k)) + w_arc sum_k ||p_{k+1} - p_k||^2

The convex subproblem (subproblem.py) is its linearisation L at (xbar, ubar):
L(xbar) = J(xbar). Each iteration: solve, rho = (J(xbar) - J(x*)) / (J(xbar) - L(x*)) (the trust-region ratio);
rho < rho0: reject, shrink the trust scale; rho < rho1: accept, shrink;
rho >= rho2: accept, grow; otherwise accept. Converged when the predicted
reduction is below tol * max(1, |J|), or three accepted steps in a row each
improved J by less than progress_tol * |J| (the iterate creeps along the trust
boundary), and in both cases the iterate's true max defect is below defect_tol. A solver status other than Solved/AlmostSolved ends the
loop with that status and the last accepted iterate.

``RefineOptions.step.curvature = "bfgs"`` adds sum_k 1/2 (z_k - zbar_k)' H_k (z_k - zbar_k)
to every subproblem, H_k a model of the Lagrangian's curvature over edge k's
(x_k, u_k): exact at the start and every ``step.curvature_refresh`` iterations,
damped block BFGS between (refine/curvature.py).
The fixed points are the same; the paper's subproblem (the default) has no
such term.

The returned trajectory is re-simulated from x_start with the final controls
through the true edge rollouts (C++ model), so it follows the nonlinear
dynamics exactly. ``max_defect`` is the optimised iterate's per-edge defect
max_k ||x_{k+1} - f_edge(x_k, u_k)||_inf (<= defect_tol when converged);
``metrics["resim_deviation"]`` how far the re-simulated knots drift from the
optimised ones (defects accumulate along the chain).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from riskplan import _core
from riskplan.angles import wrap_angle
from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.planning.control import control_effort
from riskplan.planning.metrics import stage_metrics
from riskplan.planning.trajectory import HasTrajectory, Trajectory
from riskplan.refine.curvature import BlockBfgs, exact_blocks, lagrangian_gradient
from riskplan.refine.linearize import edge_functions
from riskplan.refine.options import RefineOptions
from riskplan.refine.subproblem import ConvexSubproblem


@dataclass(frozen=True)
class ScpIteration:
    iteration: int
    cost: float            # J at the accepted iterate after this iteration
    predicted: float       # J(xbar) - L(x*)
    actual: float          # J(xbar) - J(x*)
    rho: float             # actual / predicted, the trust-region ratio
    accepted: bool
    risk: float            # sum_k CVaR(R_k) at the candidate
    max_defect: float      # true max defect of the candidate (inf-norm)
    trust: float           # trust scale used
    solve_s: float         # Clarabel solve
    setup_s: float         # Clarabel setup (factorisation structure)
    jacobian_s: float      # JAX linearisation
    assembly_s: float      # building A, b
    status: str


@dataclass(frozen=True)
class RefineResult(HasTrajectory):
    """The result of a refinement (SCP or Ipopt).

    status: SCP's "converged", "max_iterations", "trust_region_collapsed" or "solver_<status>"; Ipopt's
    "converged", "feasible_max_iterations" or "ipopt_<message>". trajectory (riskplan.planning.trajectory:
    states (K+1, 5) re-simulated, controls (K, 2), durations (K,), substeps (K,), dense (N, 6), also read as the
    result's own attributes), optimised_states (K+1, 5) the optimiser's knots, metrics (read-only:
    riskplan.planning.metrics.stage_metrics plus the refinement's own), log of ScpIteration, timings.
    """

    status: str
    converged: bool
    trajectory: Trajectory
    optimised_states: np.ndarray
    max_defect: float
    cost: float
    initial_cost: float
    metrics: MappingProxyType
    log: tuple
    timings: dict
    options: dict = field(repr=False)


class RefineProblem:
    """Everything fixed during one refinement: model, scenario, set M, sizes, compiled functions, the C++
    planning problem and the scale the metrics report on (``scoring``: the plan's AO-RRT options)."""

    def __init__(self, scenario, model: RoverModelFile, conformal: ConformalSet, substeps, options: RefineOptions,
                 problem: "_core.PlanningProblem | None" = None, scoring: "_core.AoRrtOptions | None" = None):
        from riskplan.planning import build_problem

        self.scenario, self.model, self.options = scenario, model, options
        self.conformal = conformal
        self.problem = problem if problem is not None else build_problem(scenario, model, conformal)
        # without a plan's AO-RRT options, the metrics are on the refinement's own CVaR tail and gains
        self.scoring = scoring if scoring is not None else _core.AoRrtOptions(alpha=options.objective.alpha,
                                                                             control=options.control)
        self.disturbances = np.asarray(conformal.grid, dtype=float)
        self.n = np.asarray(substeps, dtype=np.int64)
        self.K, self.M = len(self.n), len(self.disturbances)
        # the riskiest disturbances whose gradients the linearisation takes: at least the CVaR tail's
        # ceil(alpha M) and one more; 0 (or all of M) for every gradient
        a = options.step.active_gradients
        tail = int(np.ceil(options.objective.alpha * self.M - 1e-12)) + 1
        self.active = 0 if a == 0 or max(a, tail) >= self.M else max(a, tail)
        p = model.rover
        self.dt = p.dt
        self.durations = self.n * p.dt
        self.rover = model.rover_model()
        self.x_start = np.array(scenario.start, dtype=float)
        self.u_min = np.array([p.v_cmd_min, p.omega_cmd_min])
        self.u_max = np.array([p.v_cmd_max, p.omega_cmd_max])
        self.fns = edge_functions(model, scenario, options.control, options.objective.beta)
        self.sub = ConvexSubproblem(self.K, self.M, self.durations, scenario.workspace, scenario.robot_radius,
                                    self.u_min, self.u_max, options)

    def resimulate(self, u):
        """The true trajectory of controls u (K, 2) from the scenario's start, w = 0, through the C++ model:
        (knots (K+1, 5), dense (N, 6) rows [t, x])."""
        steps = np.repeat(np.asarray(u, dtype=float), self.n, axis=0)
        states = np.asarray(self.rover.rollout_controls(self.x_start, steps, np.zeros((1, 2))))
        knots = states[np.concatenate([[0], np.cumsum(self.n)])]
        dense = np.column_stack([self.dt * np.arange(len(states)), states])
        return knots, dense

    def goal_for(self, x_end):
        g = np.array(self.scenario.goal, dtype=float)
        g[2] = x_end[2] + wrap_angle(g[2] - x_end[2])  # the goal heading nearest the path's
        return g

    def cvar(self, R):
        return np.array([_core.empirical_cvar(r, self.options.objective.alpha) for r in R])

    def cost(self, x, u, goal, ev=None):
        """(J, parts) of the penalised nonlinear cost at (x, u); ``ev`` (an Evaluation or a Linearization
        at (x, u)) saves the rollouts when the caller has them."""
        o = self.options.objective
        ev = ev if ev is not None else self.fns.evaluate(x, u, self.n, self.disturbances)
        effort = control_effort(u, self.durations, self.options.control)
        risk = float(np.sum(self.cvar(ev.R)))
        defect = np.abs(x[1:] - ev.f)
        term = float(np.sum(np.abs(x[-1] - goal)))
        sdf = float(np.sum(np.maximum(0.0, o.d_safe - ev.h)))
        arc = float(np.sum(np.diff(x[:, :2], axis=0) ** 2))
        J = o.w_u * effort + o.w_risk * risk + o.w_term * term + o.w_nu * float(defect.sum()) + o.w_sdf * sdf + o.w_arc * arc
        return J, {"effort": effort, "risk": risk, "max_defect": float(defect.max()) if defect.size else 0.0,
                   "terminal": term, "sdf_violation": sdf, "arc": arc}


def setup(scenario, states, controls, substeps, model=None, conformal=None, options=None, problem=None, scoring=None):
    """(RefineProblem, states (K+1, 5), controls (K, 2)) with defaults and shape checks; shared by the refiners."""
    options = options or RefineOptions()
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    prob = RefineProblem(scenario, model, conformal, substeps, options, problem, scoring)
    x = np.array(states, dtype=float)
    u = np.array(controls, dtype=float)
    if x.shape != (prob.K + 1, 5) or u.shape != (prob.K, 2):
        raise ValueError(f"refine: expected states ({prob.K + 1}, 5) and controls ({prob.K}, 2) for "
                         f"{prob.K} edges, got {x.shape} and {u.shape}")
    return prob, x, u


def _next_trust_scale(trust, trust_scale: float, rho: float, accepted: bool) -> float:
    """The trust-region rule (RefineOptions.trust): shrink on rejection or a poor model (rho < rho1), grow on a
    good one (>= rho2)."""
    if not accepted:
        return trust_scale / trust.shrink
    if rho < trust.rho1:
        return max(trust_scale / trust.shrink, trust.scale_min * 0.5)
    if rho >= trust.rho2:
        return min(trust_scale * trust.grow, trust.scale_max)
    return trust_scale


class _ScpLoop:
    """The iterate of one SCP refinement and the steps that improve it (refine_scp runs it). One compiled JAX
    call per iteration: the linearisation at each candidate also gives its cost, and it is the next
    linearisation when the candidate is accepted."""

    def __init__(self, prob: RefineProblem, xbar, ubar, subproblem=None, callback=None, trust_scale=None):
        o = prob.options
        if o.step.curvature == "bfgs" and subproblem is not None:
            raise ValueError("refine_scp: RefineOptions.step.curvature 'bfgs' needs the built-in subproblem")
        self.prob, self.subproblem, self.callback = prob, subproblem, callback
        self.xbar, self.ubar = xbar, ubar
        self.goal = prob.goal_for(xbar[-1])
        self.trust_scale = o.trust.scale_initial if trust_scale is None else float(
            np.clip(trust_scale, o.trust.scale_min, o.trust.scale_max))
        self.log, self.stalled = [], 0
        self.totals = {"jacobian_s": 0.0, "assembly_s": 0.0, "solve_s": 0.0, "setup_s": 0.0}
        t0 = time.perf_counter()
        self.lin = prob.fns.linearize(xbar, ubar, prob.n, prob.disturbances, prob.active)
        self.totals["jacobian_s"] += time.perf_counter() - t0
        self.J, self.parts = prob.cost(xbar, ubar, self.goal, self.lin)
        self.J0 = self.J
        self.bfgs = BlockBfgs(prob.K) if o.step.curvature == "bfgs" else None
        self.bar = _progress_bar(o)

    def run(self) -> str:
        """Iterate to a status: "converged", "max_iterations", "trust_region_collapsed" or "solver_<status>"."""
        status = "max_iterations"
        for it in range(1, self.prob.options.stop.max_iterations + 1):
            done = self.iterate(it)
            if done:
                status = done
                break
        if self.bar is not None:
            self.bar.close()
        return status

    def _solve(self):
        """(solution, assembly time s) of the subproblem at the iterate; the times go into ``totals``."""
        prob, t = self.prob, self.totals
        t1 = time.perf_counter()
        if self.subproblem is None:
            A, b = prob.sub.assemble(self.lin, self.xbar, self.ubar, prob.x_start, self.goal, self.trust_scale)
            t2 = time.perf_counter()
            sol = prob.sub.solve(A, b)
            t["setup_s"] += sol.setup_time_s
        else:  # an external modelling layer: its own time (setup_time_s) counts as assembly
            sol = self.subproblem(prob, self.lin, self.xbar, self.ubar, self.goal, self.trust_scale)
            t2 = t1 + sol.setup_time_s
        t["assembly_s"] += t2 - t1
        t["solve_s"] += sol.solve_time_s
        return sol, t2 - t1

    def _set_curvature(self) -> None:
        t0 = time.perf_counter()
        self.prob.sub.set_curvature(self.bfgs.H, self.xbar, self.ubar)
        self.totals["assembly_s"] += time.perf_counter() - t0  # the curvature model counts as assembly

    def _curved_solve(self):
        """The subproblem with the curvature term; one that fails is solved again without it."""
        if self.bfgs is not None:
            self._set_curvature()
        sol, assembly_s = self._solve()
        if not sol.solved and self.bfgs is not None and np.any(self.bfgs.H):
            self.bfgs.reset()
            self._set_curvature()
            sol, more_s = self._solve()
            assembly_s += more_s
        return sol, assembly_s

    def _observe(self, it: int, sol, lin_new) -> float:
        """Update the curvature model from one step (refine/curvature.py): the exact blocks after the first
        subproblem, every ``curvature_refresh`` iterations and after a reset, then the step's secant pair,
        accepted or not. Returns the seconds of JAX work (the exact blocks)."""
        prob, bfgs = self.prob, self.bfgs
        t_curv = time.perf_counter()
        duals = prob.sub.row_duals(sol.dual)
        jax_s = 0.0
        refresh = prob.options.step.curvature_refresh
        if it == 1 or not np.any(bfgs.H) or (refresh and (it - 1) % refresh == 0):
            t0 = time.perf_counter()
            bfgs.H = exact_blocks(prob.fns, self.xbar, self.ubar, prob.n, prob.disturbances, duals)
            jax_s = time.perf_counter() - t0
        step = np.concatenate([sol.x[:-1] - self.xbar[:-1], sol.u - self.ubar], axis=1)
        bfgs.update(step, lagrangian_gradient(lin_new, duals) - lagrangian_gradient(self.lin, duals))
        self.totals["jacobian_s"] += jax_s  # the exact blocks are JAX derivatives; the BFGS update is assembly
        self.totals["assembly_s"] += time.perf_counter() - t_curv - jax_s
        return jax_s

    def iterate(self, it: int) -> str:
        """One SCP iteration; the status that ends the loop, or "" to go on."""
        prob, o = self.prob, self.prob.options
        sol, assembly_s = self._curved_solve()
        if not sol.solved:
            self.log.append(ScpIteration(it, self.J, float("nan"), float("nan"), float("nan"), False,
                                         self.parts["risk"], self.parts["max_defect"], self.trust_scale,
                                         sol.solve_time_s, sol.setup_time_s, 0.0, assembly_s, sol.status))
            return f"solver_{sol.status}"
        t3 = time.perf_counter()
        lin_new = prob.fns.linearize(sol.x, sol.u, prob.n, prob.disturbances, prob.active)
        jacobian_s = time.perf_counter() - t3
        self.totals["jacobian_s"] += jacobian_s
        J_new, parts_new = prob.cost(sol.x, sol.u, self.goal, lin_new)
        if self.bfgs is not None:
            jacobian_s += self._observe(it, sol, lin_new)
        predicted = self.J - sol.objective
        actual = self.J - J_new
        rho = actual / predicted if predicted > 1e-12 else (1.0 if actual >= 0 else -np.inf)
        accepted = rho >= o.trust.rho0 and actual >= -1e-12
        trust_used = self.trust_scale
        if accepted:
            self.xbar, self.ubar, self.J, self.parts, self.lin = sol.x, sol.u, J_new, parts_new, lin_new
            self.stalled = self.stalled + 1 if actual < o.stop.progress_tol * abs(self.J) else 0
        self.trust_scale = _next_trust_scale(o.trust, self.trust_scale, rho, accepted)
        entry = ScpIteration(it, self.J, predicted, actual, rho, accepted, parts_new["risk"], parts_new["max_defect"],
                             trust_used, sol.solve_time_s, sol.setup_time_s, jacobian_s, assembly_s, sol.status)
        self.log.append(entry)
        self._report(entry)
        feasible = self.parts["max_defect"] <= o.stop.defect_tol
        if feasible and (predicted <= o.stop.tol * max(1.0, abs(self.J)) or self.stalled >= 3):
            return "converged"
        if self.trust_scale < o.trust.scale_min:
            return "trust_region_collapsed" if not feasible else "converged"
        return ""

    def _report(self, entry: ScpIteration) -> None:
        if self.callback is not None:
            self.callback(entry)
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(J=f"{self.J:.4g}", risk=f"{self.parts['risk']:.3g}",
                                 defect=f"{self.parts['max_defect']:.1e}", trust=f"{entry.trust:.3g}")


def _progress_bar(options: RefineOptions):
    if not options.progress:
        return None
    from tqdm import tqdm
    return tqdm(total=options.stop.max_iterations, desc="SCP", unit="it", leave=False, disable=None)  # off without a TTY


def refine_scp(scenario, states, controls, substeps, model: RoverModelFile | None = None,
               conformal: ConformalSet | None = None, options: RefineOptions | None = None,
               callback=None, subproblem=None, *, problem: "_core.PlanningProblem | None" = None,
               scoring: "_core.AoRrtOptions | None" = None, warm: "RefineResult | None" = None,
               advance: float = 0.0) -> RefineResult:
    """Refine an AO-RRT trajectory: states (K+1, 5), controls (K, 2), substeps (K,).

    ``callback(ScpIteration)`` is called after every iteration. ``subproblem``
    (for benchmarks) replaces the built-in Clarabel assembly: a callable
    ``(problem, lin, xbar, ubar, goal, trust_scale) -> SubproblemSolution``.
    ``problem``: the scenario's C++ planning problem when the caller built it (riskplan.plan builds it once);
    ``scoring``: the plan's AO-RRT options, the scale of the metrics (default: this refinement's alpha and gains).

    **Warm start** (``warm``: the previous refinement, ``advance``: the seconds of it the rover has committed
    since): the previous controls after ``advance`` (the edge it falls in cut to its remaining substeps) are
    re-attached to this scenario's start (the rover's state at the end of the committed prefix) by the true
    rollouts, re-linearised on this scenario's map, and refined from the previous final trust region. The given
    AO-RRT trajectory is refined instead (a cold start) when the warm start is infeasible on the new map, ends
    out of the goal region, or starts worse (a higher J than the cold start's); ``metrics["warm_start"]`` says
    which, and why.
    """
    t_start = time.perf_counter()
    if warm is not None:
        started = _warm_start(scenario, warm, float(advance), states, controls, substeps, model, conformal, options,
                              problem, scoring)
        if isinstance(started, tuple):
            prob, xbar, ubar, trust = started
            loop = _ScpLoop(prob, xbar, ubar, subproblem, callback, trust_scale=trust)
            status = loop.run()
            extra = {"curvature_resets": loop.bfgs.resets} if loop.bfgs is not None else {}
            return finish(prob, loop.xbar, loop.ubar, status, loop.J, loop.J0, tuple(loop.log), loop.totals,
                          t_start, loop.lin, dict(extra, warm_start="warm"))
        why = started
    prob, xbar, ubar = setup(scenario, states, controls, substeps, model, conformal, options, problem, scoring)
    loop = _ScpLoop(prob, xbar, ubar, subproblem, callback)
    status = loop.run()
    extra = {"curvature_resets": loop.bfgs.resets} if loop.bfgs is not None else {}
    if warm is not None:
        extra["warm_start"] = f"cold: {why}"
    return finish(prob, loop.xbar, loop.ubar, status, loop.J, loop.J0, tuple(loop.log), loop.totals, t_start,
                  loop.lin, extra)


def _warm_start(scenario, warm, advance, states, controls, substeps, model, conformal, options, problem, scoring):
    """(problem, xbar, ubar, trust scale) of the warm start of :func:`refine_scp`, or the reason it is refused."""
    if not len(warm.substeps):
        return "the previous refinement has no edges"
    if not advance >= 0:
        return f"advance must be >= 0 s, got {advance}"
    rest = warm.trajectory.after(advance)   # the one cut rule (Trajectory.after)
    if not len(rest.substeps):
        return "the rover has committed the whole previous plan"
    n_new = np.asarray(rest.substeps, dtype=int)
    u_new = np.asarray(rest.controls, dtype=float)
    prob, _, _ = setup(scenario, np.zeros((len(n_new) + 1, 5)), u_new, n_new, model, conformal, options, problem,
                       scoring)
    knots, dense = prob.resimulate(u_new)
    if not scenario.is_valid(dense[:, 1:3]).all():
        return "the previous plan's rest meets the new map"
    if not scenario.in_goal(knots[-1]):
        return "the previous plan's rest, re-attached to the new start, ends out of the goal region"
    cold, x_cold, u_cold = setup(scenario, states, controls, substeps, model, conformal, options, problem, scoring)
    goal = prob.goal_for(knots[-1])
    j_warm = prob.cost(knots, u_new, goal, prob.fns.linearize(knots, u_new, prob.n, prob.disturbances, prob.active))[0]
    j_cold = cold.cost(x_cold, u_cold, cold.goal_for(x_cold[-1]),
                       cold.fns.linearize(x_cold, u_cold, cold.n, cold.disturbances, cold.active))[0]
    if not j_warm <= j_cold:
        return f"the warm start's J {j_warm:.4g} is worse than the cold start's {j_cold:.4g}"
    trust = warm.log[-1].trust if warm.log else None
    return prob, knots, u_new.copy(), trust


def finish(prob: RefineProblem, xbar, ubar, status, cost, initial_cost, log, totals, t_start, lin=None,
           extra: dict | None = None) -> RefineResult:
    """Re-simulate the final controls through the true edge rollouts (C++ model) and report. ``lin``: the
    linearisation (or evaluation) at (xbar, ubar) when the caller has it; ``extra``: more metrics."""
    knots, dense = prob.resimulate(ubar)
    # per-edge defect of the optimised iterate, and how far the re-simulated chain drifts from it
    f_opt = (lin if lin is not None else prob.fns.linearize(xbar, ubar, prob.n, prob.disturbances, prob.active)).f
    max_defect = float(np.max(np.abs(xbar[1:] - f_opt)))
    ev = prob.fns.linearize(knots, ubar, prob.n, prob.disturbances, prob.active)  # the compiled call the loop uses: no second compilation
    trajectory = Trajectory.of(knots, ubar, prob.durations, prob.n, dense)
    elapsed = time.perf_counter() - t_start
    own = {
        "riskmap_cvar_sum": float(np.sum(prob.cvar(ev.R))),  # sum_k CVaR_alpha(R_k), the SCP risk (eq. 6)
        "max_defect": max_defect,
        "resim_deviation": float(np.max(np.abs(knots - xbar))),
        "min_knot_sdf": float(np.min(ev.h)),
        "iterations": len(log),
        "solver_refinement_retries": int(prob.sub.refinement_retries),  # subproblems re-solved with refinement
        "objective": float(cost),
        **(extra or {}),
    }
    metrics = stage_metrics(prob.problem, trajectory, prob.scoring, elapsed, prob.conformal.tracking_spread(),
                            extra=own)
    return RefineResult(
        status=status, converged=status == "converged", trajectory=trajectory, optimised_states=np.array(xbar),
        max_defect=max_defect, cost=float(cost), initial_cost=float(initial_cost), metrics=MappingProxyType(metrics),
        log=tuple(log), timings={**totals, "total_s": elapsed}, options=prob.options.to_dict(),
    )
