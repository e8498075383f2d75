"""Sequential convex programming on the AO-RRT trajectory (paper, "SCP
Implementation"), with SCvx's trust-region rule.

Penalised nonlinear cost of a trajectory (x, u), the function every step must
not increase:

    J = w_u sum_k ||u_k||^2_{R dt_k} + w_risk sum_k CVaR_alpha(R_{k,1..M})
        + w_term ||x_K - x_goal||_1 + w_nu sum_k ||x_{k+1} - f_edge(x_k, u_k)||_1
        + w_sdf sum_k max(0, d_safe - h(p_k)) + w_arc sum_k ||p_{k+1} - p_k||^2

The convex subproblem (subproblem.py) is its linearisation L at (xbar, ubar):
L(xbar) = J(xbar). Each iteration: solve, rho = (J(xbar) - J(x*)) / (J(xbar) - L(x*));
rho < rho0: reject, shrink the trust scale; rho < rho1: accept, shrink;
rho >= rho2: accept, grow; otherwise accept. Converged when the predicted
reduction is below tol * max(1, |J|), or three accepted steps in a row each
improved J by less than progress_tol * |J| (the iterate creeps along the trust
boundary), and in both cases the iterate's true max defect is below defect_tol. A solver status other than Solved/AlmostSolved ends the
loop with that status and the last accepted iterate.

``ScpOptions.curvature = "bfgs"`` adds sum_k 1/2 (z_k - zbar_k)' H_k (z_k - zbar_k)
to every subproblem, H_k a model of the Lagrangian's curvature over edge k's
(x_k, u_k): exact at the start and every ``curvature_refresh`` iterations,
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

import numpy as np

from riskplan import _core
from riskplan.angles import wrap_angle
from riskplan.arrays import frozen
from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.planning.control import control_effort, control_options
from riskplan.planning.metrics import trajectory_metrics
from riskplan.planning.tracking import TrackingGains
from riskplan.refine.curvature import BlockBfgs, exact_blocks, lagrangian_gradient
from riskplan.refine.linearize import edge_functions
from riskplan.refine.options import ScpOptions
from riskplan.refine.subproblem import ConvexSubproblem


@dataclass(frozen=True)
class ScpIteration:
    iteration: int
    cost: float            # J at the accepted iterate after this iteration
    predicted: float       # J(xbar) - L(x*)
    actual: float          # J(xbar) - J(x*)
    rho: float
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
class ScpResult:
    """status: "converged", "max_iterations", "trust_region_collapsed" or "solver_<status>".

    states (K+1, 5) re-simulated, controls (K, 2), durations (K,), substeps (K,),
    dense (N, 6), metrics (riskplan.planning.metrics plus cvar/defect), log of
    ScpIteration, timings.
    """

    status: str
    converged: bool
    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray
    substeps: np.ndarray
    dense: np.ndarray
    optimised_states: np.ndarray
    max_defect: float
    cost: float
    initial_cost: float
    metrics: dict
    log: tuple
    timings: dict
    options: dict = field(repr=False)


class ScpProblem:
    """Everything fixed during one refinement: model, scenario, set M, sizes, compiled functions."""

    def __init__(self, scenario, model: RoverModelFile, conformal: ConformalSet, substeps, options: ScpOptions):
        self.scenario, self.model, self.options = scenario, model, options
        self.conformal = conformal
        self.disturbances = np.asarray(conformal.grid, dtype=float)
        self.n = np.asarray(substeps, dtype=np.int64)
        self.K, self.M = len(self.n), len(self.disturbances)
        p = model.rover
        self.dt = p.dt
        self.durations = self.n * p.dt
        self.rover = model.rover_model()
        self.x_start = np.array(scenario.start, dtype=float)
        self.u_min = np.array([p.v_cmd_min, p.omega_cmd_min])
        self.u_max = np.array([p.v_cmd_max, p.omega_cmd_max])
        gains = TrackingGains.from_options(options)
        self.fns = edge_functions(model, scenario, gains, options.beta)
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
        return np.array([_core.empirical_cvar(r, self.options.alpha) for r in R])

    def cost(self, x, u, goal, ev=None):
        """(J, parts) of the penalised nonlinear cost at (x, u); ``ev`` (an Evaluation or a Linearization
        at (x, u)) saves the rollouts when the caller has them."""
        o = self.options
        ev = ev if ev is not None else self.fns.evaluate(x, u, self.n, self.disturbances)
        effort = control_effort(u, self.durations, o)
        risk = float(np.sum(self.cvar(ev.R)))
        defect = np.abs(x[1:] - ev.f)
        term = float(np.sum(np.abs(x[-1] - goal)))
        sdf = float(np.sum(np.maximum(0.0, o.d_safe - ev.h)))
        arc = float(np.sum(np.diff(x[:, :2], axis=0) ** 2))
        J = o.w_u * effort + o.w_risk * risk + o.w_term * term + o.w_nu * float(defect.sum()) + o.w_sdf * sdf + o.w_arc * arc
        return J, {"effort": effort, "risk": risk, "max_defect": float(defect.max()) if defect.size else 0.0,
                   "terminal": term, "sdf_violation": sdf, "arc": arc}


def setup(scenario, states, controls, substeps, model=None, conformal=None, options=None):
    """(ScpProblem, model, states (K+1, 5), controls (K, 2)) with defaults and shape checks; shared by the refiners."""
    options = options or ScpOptions()
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    prob = ScpProblem(scenario, model, conformal, substeps, options)
    x = np.array(states, dtype=float)
    u = np.array(controls, dtype=float)
    if x.shape != (prob.K + 1, 5) or u.shape != (prob.K, 2):
        raise ValueError(f"refine: expected states ({prob.K + 1}, 5) and controls ({prob.K}, 2) for "
                         f"{prob.K} edges, got {x.shape} and {u.shape}")
    return prob, model, x, u


def _solve_step(prob: "ScpProblem", lin, xbar, ubar, x_start, goal, trust_scale: float, subproblem, totals: dict):
    """(solution, assembly time s) of one convex subproblem; the times go into ``totals``."""
    t1 = time.perf_counter()
    if subproblem is None:
        A, b = prob.sub.assemble(lin, xbar, ubar, x_start, goal, trust_scale)
        t2 = time.perf_counter()
        sol = prob.sub.solve(A, b)
    else:  # an external modelling layer: its own time (setup_time_s) counts as assembly
        sol = subproblem(prob, lin, xbar, ubar, goal, trust_scale)
        t2 = t1 + sol.setup_time_s
    totals["assembly_s"] += t2 - t1
    totals["solve_s"] += sol.solve_time_s
    totals["setup_s"] += sol.setup_time_s if subproblem is None else 0.0
    return sol, t2 - t1


def _observe_step(prob: "ScpProblem", bfgs: BlockBfgs, it: int, sol, lin, lin_new, xbar, ubar) -> float:
    """Update the curvature model (ScpOptions.curvature 'bfgs', riskplan.refine.curvature) from one step: the
    exact blocks after the first subproblem, every ``curvature_refresh`` iterations and after a reset, then the
    step's secant pair, accepted or not. Returns the seconds of JAX work (the exact blocks)."""
    duals = prob.sub.row_duals(sol.dual)
    jax_s = 0.0
    refresh = prob.options.curvature_refresh
    if it == 1 or not np.any(bfgs.H) or (refresh and (it - 1) % refresh == 0):
        t0 = time.perf_counter()
        bfgs.H = exact_blocks(prob.fns, xbar, ubar, prob.n, prob.disturbances, duals)
        jax_s = time.perf_counter() - t0
    step = np.concatenate([sol.x[:-1] - xbar[:-1], sol.u - ubar], axis=1)
    bfgs.update(step, lagrangian_gradient(lin_new, duals) - lagrangian_gradient(lin, duals))
    return jax_s


def _next_trust_scale(options: ScpOptions, trust_scale: float, rho: float, accepted: bool) -> float:
    """The trust-region rule: shrink on rejection or a poor model (rho < rho1), grow on a good one (>= rho2)."""
    if not accepted:
        return trust_scale / options.shrink
    if rho < options.rho1:
        return max(trust_scale / options.shrink, options.trust_scale_min * 0.5)
    if rho >= options.rho2:
        return min(trust_scale * options.grow, options.trust_scale_max)
    return trust_scale


def _progress_bar(options: ScpOptions):
    if not options.progress:
        return None
    from tqdm import tqdm
    return tqdm(total=options.max_iterations, desc="SCP", unit="it", leave=False, disable=None)  # off without a TTY


def refine_scp(scenario, states, controls, substeps, model: RoverModelFile | None = None,
               conformal: ConformalSet | None = None, options: ScpOptions | None = None,
               callback=None, subproblem=None) -> ScpResult:
    """Refine an AO-RRT trajectory: states (K+1, 5), controls (K, 2), substeps (K,).

    ``callback(ScpIteration)`` is called after every iteration. ``subproblem``
    (for benchmarks) replaces the built-in Clarabel assembly: a callable
    ``(problem, lin, xbar, ubar, goal, trust_scale) -> SubproblemSolution``.
    """
    t_start = time.perf_counter()
    prob, model, xbar, ubar = setup(scenario, states, controls, substeps, model, conformal, options)
    options = prob.options
    x_start = np.array(scenario.start, dtype=float)
    goal = prob.goal_for(xbar[-1])
    trust_scale = options.trust_scale_initial
    log, status, stalled = [], "max_iterations", 0
    totals = {"jacobian_s": 0.0, "assembly_s": 0.0, "solve_s": 0.0, "setup_s": 0.0}
    bar = _progress_bar(options)
    # One compiled JAX call per iteration: the linearisation at each candidate also gives its cost, and it
    # is the next linearisation when the candidate is accepted.
    t0 = time.perf_counter()
    lin = prob.fns.linearize(xbar, ubar, prob.n, prob.disturbances)
    totals["jacobian_s"] += time.perf_counter() - t0
    J_bar, parts_bar = prob.cost(xbar, ubar, goal, lin)
    J0 = J_bar
    bfgs = None
    if options.curvature == "bfgs":
        if subproblem is not None:
            raise ValueError("refine_scp: ScpOptions.curvature 'bfgs' needs the built-in subproblem")
        bfgs = BlockBfgs(prob.K)
    for it in range(1, options.max_iterations + 1):
        if bfgs is not None:
            t_curv = time.perf_counter()
            prob.sub.set_curvature(bfgs.H, xbar, ubar)
            totals["assembly_s"] += time.perf_counter() - t_curv  # the curvature model counts as assembly
        sol, assembly_s = _solve_step(prob, lin, xbar, ubar, x_start, goal, trust_scale, subproblem, totals)
        if not sol.solved and bfgs is not None and np.any(bfgs.H):  # solve it again without the curvature term
            bfgs.reset()
            prob.sub.set_curvature(bfgs.H, xbar, ubar)
            sol, more_s = _solve_step(prob, lin, xbar, ubar, x_start, goal, trust_scale, subproblem, totals)
            assembly_s += more_s
        if not sol.solved:
            status = f"solver_{sol.status}"
            log.append(ScpIteration(it, J_bar, float("nan"), float("nan"), float("nan"), False, parts_bar["risk"],
                                    parts_bar["max_defect"], trust_scale, sol.solve_time_s, sol.setup_time_s, 0.0,
                                    assembly_s, sol.status))
            break
        t3 = time.perf_counter()
        lin_new = prob.fns.linearize(sol.x, sol.u, prob.n, prob.disturbances)
        jacobian_s = time.perf_counter() - t3
        totals["jacobian_s"] += jacobian_s
        J_new, parts_new = prob.cost(sol.x, sol.u, goal, lin_new)
        if bfgs is not None:
            t_curv = time.perf_counter()
            exact_s = _observe_step(prob, bfgs, it, sol, lin, lin_new, xbar, ubar)
            jacobian_s += exact_s  # the exact blocks are JAX derivatives; the BFGS update counts as assembly
            totals["jacobian_s"] += exact_s
            totals["assembly_s"] += time.perf_counter() - t_curv - exact_s
        predicted = J_bar - sol.objective
        actual = J_bar - J_new
        rho = actual / predicted if predicted > 1e-12 else (1.0 if actual >= 0 else -np.inf)
        accepted = rho >= options.rho0 and actual >= -1e-12
        trust_scale_used = trust_scale
        if accepted:
            xbar, ubar, J_bar, parts_bar, lin = sol.x, sol.u, J_new, parts_new, lin_new
        trust_scale = _next_trust_scale(options, trust_scale, rho, accepted)
        entry = ScpIteration(it, J_bar, predicted, actual, rho, accepted, parts_new["risk"], parts_new["max_defect"],
                             trust_scale_used, sol.solve_time_s, sol.setup_time_s, jacobian_s, assembly_s, sol.status)
        log.append(entry)
        if callback is not None:
            callback(entry)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(J=f"{J_bar:.4g}", risk=f"{parts_bar['risk']:.3g}", defect=f"{parts_bar['max_defect']:.1e}",
                            trust=f"{trust_scale_used:.3g}")
        if accepted:
            stalled = stalled + 1 if actual < options.progress_tol * abs(J_bar) else 0
        feasible = parts_bar["max_defect"] <= options.defect_tol
        if feasible and (predicted <= options.tol * max(1.0, abs(J_bar)) or stalled >= 3):
            status = "converged"
            break
        if trust_scale < options.trust_scale_min:
            status = "trust_region_collapsed" if parts_bar["max_defect"] > options.defect_tol else "converged"
            break
    if bar is not None:
        bar.close()
    result = finish(prob, scenario, model, xbar, ubar, status, J_bar, J0, tuple(log), totals, t_start, lin)
    if bfgs is not None:
        result.metrics["curvature_resets"] = bfgs.resets  # subproblems solved again without the curvature term
    return result


def finish(prob: "ScpProblem", scenario, model, xbar, ubar, status, cost, initial_cost, log, totals, t_start,
           lin=None):
    """Re-simulate the final controls through the true edge rollouts (C++ model) and report. ``lin``: the
    linearisation (or evaluation) at (xbar, ubar) when the caller has it."""
    options = prob.options
    knots, dense = prob.resimulate(ubar)
    # per-edge defect of the optimised iterate, and how far the re-simulated chain drifts from it
    f_opt = (lin if lin is not None else prob.fns.linearize(xbar, ubar, prob.n, prob.disturbances)).f
    max_defect = float(np.max(np.abs(xbar[1:] - f_opt)))
    resim_deviation = float(np.max(np.abs(knots - xbar)))
    elapsed = time.perf_counter() - t_start
    metrics = trajectory_metrics(scenario, knots, ubar, prob.durations, dense, elapsed, control_options(options))
    ev = prob.fns.linearize(knots, ubar, prob.n, prob.disturbances)  # the compiled call the loop uses: no second compilation
    metrics["riskmap_cvar_sum"] = float(np.sum(prob.cvar(ev.R)))  # sum_k CVaR_alpha(R_k), the SCP risk (eq. 6)
    # the AO-RRT edge CVaR (RiskSDF violation of the tracked ensemble), so stages compare on one scale
    from riskplan.planning import aorrt_options, build_problem
    from riskplan.planning.collision_probability import collision_metrics
    scoring = aorrt_options(alpha=options.alpha, k_x=options.k_x, k_y=options.k_y, k_theta=options.k_theta)
    problem = build_problem(scenario, model, prob.conformal)
    score = _core.score_path(problem, scoring, ubar, prob.n.astype(np.int32))
    metrics["cvar_sum"] = float(score.cvar_sum)
    metrics["cvar_alpha"] = float(options.alpha)  # riskplan.plan rescores at the AO-RRT planner's alpha
    metrics["max_defect"] = max_defect
    metrics["resim_deviation"] = resim_deviation
    metrics["min_knot_sdf"] = float(np.min(ev.h))
    metrics["iterations"] = len(log)
    metrics["solver_refinement_retries"] = int(prob.sub.refinement_retries)  # subproblems re-solved with refinement
    metrics["objective"] = float(cost)
    metrics.update(collision_metrics(scenario, dense, model, prob.conformal, control_options(options), problem))
    timings = {**totals, "total_s": elapsed}
    return ScpResult(
        status=status, converged=status == "converged", states=frozen(knots), controls=frozen(ubar),
        durations=frozen(prob.durations), substeps=np.array(prob.n), dense=frozen(dense),
        optimised_states=frozen(xbar), max_defect=max_defect, cost=float(cost), initial_cost=float(initial_cost),
        metrics=metrics, log=tuple(log), timings=timings, options=options.to_dict(),
    )
