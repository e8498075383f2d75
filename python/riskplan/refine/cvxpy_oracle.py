"""The paper's convex subproblem (eqs. 7-8) written independently in CVXPY: the
correctness oracle of riskplan's own Clarabel assembly (refine/subproblem.py;
tests/python/test_scp.py solves both and compares) and the modelling-layer peer
of benchmarks/bench_scp.py. CVXPY is a test and benchmark dependency, imported
on first use.

Built once with Parameters (DPP) and re-solved with new values
(:func:`parametrised`), or built anew each iteration (:func:`rebuilt`); both
call Clarabel with riskplan's own Clarabel settings, so a comparison measures
the modelling layer. Decision variables carry the names of the subproblem's
layout: var (the VaR level of each edge's CVaR epigraph), cvar_slack,
defect_plus / defect_minus (the split virtual controls), term_plus /
term_minus (the terminal slacks), sdf_slack.
"""

from __future__ import annotations

import time

import numpy as np

from riskplan.refine.subproblem import SubproblemSolution


def build(prob):
    """(cvxpy Problem, parameters, variables) of the subproblem of ``prob`` (a RefineProblem)."""
    import cvxpy as cp

    o, K, M = prob.options.objective, prob.K, prob.M
    c = prob.options.control
    x = cp.Variable((K + 1, 5)); u = cp.Variable((K, 2)); var = cp.Variable(K)
    cvar_slack = cp.Variable((K, M), nonneg=True)
    defect_plus = cp.Variable((K, 5), nonneg=True); defect_minus = cp.Variable((K, 5), nonneg=True)
    term_plus = cp.Variable(5, nonneg=True); term_minus = cp.Variable(5, nonneg=True)
    sdf_slack = cp.Variable(K + 1, nonneg=True)
    P = {"A": [cp.Parameter((5, 5)) for _ in range(K)], "B": [cp.Parameter((5, 2)) for _ in range(K)],
         "d": cp.Parameter((K, 5)), "gs": [cp.Parameter((M, 5)) for _ in range(K)],
         "gu": [cp.Parameter((M, 2)) for _ in range(K)], "Rt": cp.Parameter((K, M)),
         "dh": cp.Parameter((K + 1, 2)), "sdf_rhs": cp.Parameter(K + 1), "xbar": cp.Parameter((K + 1, 5)),
         "ubar": cp.Parameter((K, 2)), "goal": cp.Parameter(5), "trust_scale": cp.Parameter(nonneg=True)}
    dt = prob.durations
    effort = cp.sum(cp.multiply(c.effort_weight_v * dt, cp.square(u[:, 0])) +
                    cp.multiply(c.effort_weight_omega * dt, cp.square(u[:, 1])))
    objective = (o.w_u * effort + o.w_risk * cp.sum(var + cp.sum(cvar_slack, axis=1) / (o.alpha * M))
                 + o.w_term * cp.sum(term_plus + term_minus) + o.w_nu * cp.sum(defect_plus + defect_minus)
                 + o.w_sdf * cp.sum(sdf_slack) + o.w_arc * cp.sum_squares(x[1:, :2] - x[:-1, :2]))
    cons = [x[0] == np.asarray(prob.scenario.start), x[K] == P["goal"] + term_plus - term_minus]
    for k in range(K):
        cons.append(x[k + 1] == P["d"][k] + P["A"][k] @ x[k] + P["B"][k] @ u[k] + defect_plus[k] - defect_minus[k])
        cons.append(cvar_slack[k] >= P["Rt"][k] + P["gs"][k] @ x[k] + P["gu"][k] @ u[k] - var[k])
    cons.append(cp.sum(cp.multiply(P["dh"], x[:, :2]), axis=1) >= P["sdf_rhs"] - sdf_slack)
    tx = np.tile(np.asarray(prob.options.trust.radius_x), (K + 1, 1))
    tu = np.tile(np.asarray(prob.options.trust.radius_u), (K, 1))
    cons += [u >= prob.u_min, u <= prob.u_max, x[:, :2] >= prob.sub.pos_lo, x[:, :2] <= prob.sub.pos_hi,
             x - P["xbar"] <= P["trust_scale"] * tx, P["xbar"] - x <= P["trust_scale"] * tx,
             u - P["ubar"] <= P["trust_scale"] * tu, P["ubar"] - u <= P["trust_scale"] * tu]
    return cp.Problem(cp.Minimize(objective), cons), P, (x, u, var, cvar_slack, defect_plus, defect_minus)


def fill(P, prob, lin, xbar, ubar, goal, trust_scale) -> None:
    """Set the parameters to the linearisation ``lin`` at (xbar, ubar), the goal and the trust scale."""
    for k in range(prob.K):
        P["A"][k].value, P["B"][k].value = lin.A[k], lin.B[k]
        P["gs"][k].value, P["gu"][k].value = lin.gs[k], lin.gu[k]
    P["d"].value = lin.f - np.einsum("kij,kj->ki", lin.A, xbar[:-1]) - np.einsum("kij,kj->ki", lin.B, ubar)
    P["Rt"].value = lin.R - np.einsum("kmj,kj->km", lin.gs, xbar[:-1]) - np.einsum("kmj,kj->km", lin.gu, ubar)
    P["dh"].value = lin.dh
    P["sdf_rhs"].value = prob.options.objective.d_safe - lin.h + np.sum(lin.dh * xbar[:, :2], axis=1)
    P["xbar"].value, P["ubar"].value, P["goal"].value, P["trust_scale"].value = xbar, ubar, goal, trust_scale


def _solution(pr, variables, t_build, t_solve):
    x, u, var, cvar_slack, defect_plus, defect_minus = variables
    ok = pr.status in ("optimal", "optimal_inaccurate")
    return SubproblemSolution(status="Solved" if ok else pr.status, solved=ok, x=x.value, u=u.value, var=var.value,
                              cvar_slack=cvar_slack.value, nu=None if not ok else defect_plus.value - defect_minus.value,
                              objective=float(pr.value) if ok else float("nan"), z=None, solve_time_s=t_solve,
                              setup_time_s=t_build, iterations=0)


def clarabel_settings(prob) -> dict:
    """riskplan's own Clarabel settings (tolerances, iterative refinement), so that both loops solve alike and
    the comparison measures the modelling layer."""
    st = prob.sub.settings
    return {k: getattr(st, k) for k in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio",
                                        "iterative_refinement_enable", "direct_solve_method")}


def _solve(pr, P, variables, prob, lin, xbar, ubar, goal, trust_scale, t0):
    import cvxpy as cp

    fill(P, prob, lin, xbar, ubar, goal, trust_scale)
    t1 = time.perf_counter()
    pr.solve(solver=cp.CLARABEL, **clarabel_settings(prob))
    t2 = time.perf_counter()
    st = pr.solver_stats.solve_time
    return _solution(pr, variables, t1 - t0 + (t2 - t1 - st), st)


def rebuilt():
    """A subproblem callable (refine_scp's ``subproblem``) that builds the CVXPY problem anew each iteration."""
    def solve(prob, lin, xbar, ubar, goal, trust_scale):
        t0 = time.perf_counter()
        pr, P, variables = build(prob)
        return _solve(pr, P, variables, prob, lin, xbar, ubar, goal, trust_scale, t0)
    return solve


def parametrised():
    """A subproblem callable that builds once (DPP) and re-solves with new parameter values."""
    cache = {}

    def solve(prob, lin, xbar, ubar, goal, trust_scale):
        t0 = time.perf_counter()
        if "pr" not in cache:
            cache["pr"], cache["P"], cache["vars"] = build(prob)
        return _solve(cache["pr"], cache["P"], cache["vars"], prob, lin, xbar, ubar, goal, trust_scale, t0)
    return solve
