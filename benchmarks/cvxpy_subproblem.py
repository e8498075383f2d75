"""The SCP subproblem written in CVXPY, for the benchmark only (CVXPY is a
test/benchmark dependency): rebuilt from scratch every iteration, or built
once with Parameters (DPP) and re-solved with new parameter values. Both
call Clarabel underneath with riskplan's own Clarabel settings, like
riskplan's own assembly."""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from riskplan.refine.subproblem import SubproblemSolution


def _build(prob, param: bool):
    o, K, M = prob.options, prob.K, prob.M
    x = cp.Variable((K + 1, 5)); u = cp.Variable((K, 2)); tau = cp.Variable(K); e = cp.Variable((K, M), nonneg=True)
    nup = cp.Variable((K, 5), nonneg=True); num = cp.Variable((K, 5), nonneg=True)
    tp = cp.Variable(5, nonneg=True); tm = cp.Variable(5, nonneg=True); sig = cp.Variable(K + 1, nonneg=True)
    P = {"A": [cp.Parameter((5, 5)) for _ in range(K)], "B": [cp.Parameter((5, 2)) for _ in range(K)],
         "d": cp.Parameter((K, 5)), "gs": [cp.Parameter((M, 5)) for _ in range(K)],
         "gu": [cp.Parameter((M, 2)) for _ in range(K)], "Rt": cp.Parameter((K, M)),
         "dh": cp.Parameter((K + 1, 2)), "sdf_rhs": cp.Parameter(K + 1), "xbar": cp.Parameter((K + 1, 5)),
         "ubar": cp.Parameter((K, 2)), "goal": cp.Parameter(5), "trust_scale": cp.Parameter(nonneg=True)}
    dt = prob.durations
    effort = cp.sum(cp.multiply(o.effort_weight_v * dt, cp.square(u[:, 0])) +
                    cp.multiply(o.effort_weight_omega * dt, cp.square(u[:, 1])))
    obj = (o.w_u * effort + o.w_risk * cp.sum(tau + cp.sum(e, axis=1) / (o.alpha * M)) + o.w_term * cp.sum(tp + tm)
           + o.w_nu * cp.sum(nup + num) + o.w_sdf * cp.sum(sig) + o.w_arc * cp.sum_squares(x[1:, :2] - x[:-1, :2]))
    cons = [x[0] == np.asarray(prob.scenario.start), x[K] == P["goal"] + tp - tm]
    for k in range(K):
        cons.append(x[k + 1] == P["d"][k] + P["A"][k] @ x[k] + P["B"][k] @ u[k] + nup[k] - num[k])
        cons.append(e[k] >= P["Rt"][k] + P["gs"][k] @ x[k] + P["gu"][k] @ u[k] - tau[k])
    cons.append(cp.sum(cp.multiply(P["dh"], x[:, :2]), axis=1) >= P["sdf_rhs"] - sig)
    tx, tu = np.asarray(o.trust_x), np.asarray(o.trust_u)
    cons += [u >= prob.u_min, u <= prob.u_max, x[:, :2] >= prob.sub.pos_lo, x[:, :2] <= prob.sub.pos_hi,
             x - P["xbar"] <= P["trust_scale"] * np.tile(tx, (K + 1, 1)), P["xbar"] - x <= P["trust_scale"] * np.tile(tx, (K + 1, 1)),
             u - P["ubar"] <= P["trust_scale"] * np.tile(tu, (K, 1)), P["ubar"] - u <= P["trust_scale"] * np.tile(tu, (K, 1))]
    return cp.Problem(cp.Minimize(obj), cons), P, (x, u, tau, e, nup, num)


def _fill(P, prob, lin, xbar, ubar, goal, trust_scale):
    o = prob.options
    for k in range(prob.K):
        P["A"][k].value, P["B"][k].value = lin.A[k], lin.B[k]
        P["gs"][k].value, P["gu"][k].value = lin.gs[k], lin.gu[k]
    P["d"].value = lin.f - np.einsum("kij,kj->ki", lin.A, xbar[:-1]) - np.einsum("kij,kj->ki", lin.B, ubar)
    P["Rt"].value = lin.R - np.einsum("kmj,kj->km", lin.gs, xbar[:-1]) - np.einsum("kmj,kj->km", lin.gu, ubar)
    P["dh"].value = lin.dh
    P["sdf_rhs"].value = o.d_safe - lin.h + np.sum(lin.dh * xbar[:, :2], axis=1)
    P["xbar"].value, P["ubar"].value, P["goal"].value, P["trust_scale"].value = xbar, ubar, goal, trust_scale


def _solution(pr, vars_, t_build, t_solve):
    x, u, tau, e, nup, num = vars_
    ok = pr.status in ("optimal", "optimal_inaccurate")
    return SubproblemSolution(status="Solved" if ok else pr.status, solved=ok, x=x.value, u=u.value, var=tau.value,
                              cvar_slack=e.value, nu=None if not ok else nup.value - num.value,
                              objective=float(pr.value) if ok else float("nan"), z=None, solve_time_s=t_solve,
                              setup_time_s=t_build, iterations=0)


def clarabel_settings(prob) -> dict:
    """riskplan's own Clarabel settings (tolerances, iterative refinement), so that both loops solve alike and
    the comparison measures the modelling layer."""
    st = prob.sub.settings
    return {k: getattr(st, k) for k in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio",
                                        "iterative_refinement_enable", "direct_solve_method")}


def rebuilt():
    """A subproblem callable that builds the CVXPY problem anew each iteration."""
    def solve(prob, lin, xbar, ubar, goal, trust_scale):
        t0 = time.perf_counter()
        pr, P, vars_ = _build(prob, param=False)
        _fill(P, prob, lin, xbar, ubar, goal, trust_scale)
        t1 = time.perf_counter()
        pr.solve(solver=cp.CLARABEL, **clarabel_settings(prob))
        t2 = time.perf_counter()
        return _solution(pr, vars_, t1 - t0 + (t2 - t1 - pr.solver_stats.solve_time), pr.solver_stats.solve_time)
    return solve


def parametrised():
    """A subproblem callable that builds once (DPP) and re-solves with new parameter values."""
    cache = {}

    def solve(prob, lin, xbar, ubar, goal, trust_scale):
        t0 = time.perf_counter()
        if "pr" not in cache:
            cache["pr"], cache["P"], cache["vars"] = _build(prob, param=True)
        _fill(cache["P"], prob, lin, xbar, ubar, goal, trust_scale)
        t1 = time.perf_counter()
        cache["pr"].solve(solver=cp.CLARABEL, **clarabel_settings(prob))
        t2 = time.perf_counter()
        st = cache["pr"].solver_stats.solve_time
        return _solution(cache["pr"], cache["vars"], t1 - t0 + (t2 - t1 - st), st)
    return solve
