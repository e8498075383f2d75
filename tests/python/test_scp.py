"""SCP refinement: the assembled subproblem equals the same subproblem in
CVXPY; JAX Jacobians and risk gradients match finite differences; accepted
steps never increase the penalised cost; the result follows the true
dynamics, respects the control bounds and the SDF constraint; w_risk > 0
lowers the CVaR of a risky start; Ipopt solves the same problem."""

from __future__ import annotations

import numpy as np
import pytest

import riskplan
from riskplan.dynamics import load_conformal, load_model
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.planning import plan_aorrt
from riskplan.refine import RefineOptions, refine_scp
from riskplan.refine.linearize import edge_functions
from riskplan.refine.scp import RefineProblem

def _small():
    return riskplan.scenario_from_dict({
        "name": "small", "workspace": [4.0, 3.0], "robot": {"radius": 0.2},
        "start": [0.5, 1.5, 0.0, 0.0, 0.0], "goal": [3.3, 1.5, 0.0, 0.0, 0.0], "goal_tolerance": {"position": 0.25},
        "obstacles": [{"circle": {"center": [1.9, 1.85], "radius": 0.3}, "sigma": 0.25},
                      {"polygon": [[1.6, 0.3], [2.2, 0.3], [2.2, 0.8], [1.6, 0.8]], "sigma": 0.05}],
    })


@pytest.fixture(scope="module")
def small():
    return _small()


@pytest.fixture(scope="module")
def initial(small):
    # a start the paper's step converges from within 80 iterations (on this map 5 of seeds 1-8 still end at
    # max_iterations, creeping at a 0.1% gain per step, where the curvature step converges on all 8; seed 5 hugs
    # the workspace's top edge, which the subproblem bounds at the knots only, so its dense substeps overshoot the
    # bound by 0.6 mm and riskplan.plan's acceptance rule keeps the AO-RRT plan); tests of the other statuses below
    p = plan_aorrt(small, max_iterations=3000, time_limit=60.0, seed=1, risk_weight=0.0)
    assert p.has_solution
    return p


@pytest.fixture(scope="module")
def refined(small, initial):
    return refine_scp(small, initial.states, initial.controls, initial.substeps,
                      options=RefineOptions.from_overrides({"progress": False, "stop": {"max_iterations": 80},
                                                            "step": {"curvature": "none"}}))  # the paper's step


def test_jacobians_match_finite_differences(small, initial):
    model, W = load_model(), np.asarray(load_conformal().grid)
    fns = edge_functions(model, small, DEFAULT_CONTROL, 50.0)
    n = np.asarray(initial.substeps)
    x, u = np.array(initial.states), np.array(initial.controls)
    lin = fns.linearize(x, u, n, W)
    k, h = min(2, len(n) - 1), 1e-6

    def central(j, on_state):
        """(evaluate at +h, evaluate at -h) along coordinate j of the state (or control) of knot/edge k."""
        base = x if on_state else u
        d = np.zeros(base.shape[1]); d[j] = h
        p, m = base.copy(), base.copy(); p[k] += d; m[k] -= d
        return ((fns.evaluate(p, u, n, W), fns.evaluate(m, u, n, W)) if on_state
                else (fns.evaluate(x, p, n, W), fns.evaluate(x, m, n, W)))

    for j in range(5):
        fp, fm = central(j, True)
        np.testing.assert_allclose((fp.f[k] - fm.f[k]) / (2 * h), lin.A[k][:, j], atol=1e-6)
        np.testing.assert_allclose((fp.R[k] - fm.R[k]) / (2 * h), lin.gs[k][:, j], atol=1e-5)
        if j < 2:
            np.testing.assert_allclose((fp.h[k] - fm.h[k]) / (2 * h), lin.dh[k][j], atol=1e-6)
    for j in range(2):
        fp, fm = central(j, False)
        np.testing.assert_allclose((fp.f[k] - fm.f[k]) / (2 * h), lin.B[k][:, j], atol=1e-6)
        np.testing.assert_allclose((fp.R[k] - fm.R[k]) / (2 * h), lin.gu[k][:, j], atol=1e-5)


def test_risk_aggregate_is_logsumexp_of_tracked_riskmap(small, initial):
    """R_{k,m} = (1/beta) log sum_i exp(beta RiskMap(x_i)) over the tracked substeps (eq. 6), checked in C++."""
    from riskplan import _core
    from riskplan.planning import build_problem
    beta, W = 50.0, np.asarray(load_conformal().grid)
    fns = edge_functions(load_model(), small, DEFAULT_CONTROL, beta)
    ev = _core.EdgeEvaluator(build_problem(small))
    R = fns.evaluate(np.array(initial.states), np.array(initial.controls), np.asarray(initial.substeps), W).R
    for k in range(min(4, len(initial.controls))):
        n = int(initial.substeps[k])
        ok, ref = ev.reference(initial.states[k], initial.controls[k], n)
        tracked = ev.track(ref, initial.controls[k], keep_states=True).tracked.reshape(len(W), n + 1, 5)
        for m in range(len(W)):
            r = small.risk_map(tracked[m, 1:, :2])
            assert R[k, m] == pytest.approx(np.log(np.sum(np.exp(beta * r))) / beta, abs=1e-9)


def _cvxpy_solve(prob: RefineProblem, lin, xbar, ubar, goal, trust_scale):
    """The subproblem of the paper written independently in CVXPY (riskplan.refine.cvxpy_oracle), same data."""
    pytest.importorskip("cvxpy")  # the test extra installs it; CI fails on any skip
    from riskplan.refine.cvxpy_oracle import build, fill

    pr, P, (x, u, *_) = build(prob)
    fill(P, prob, lin, xbar, ubar, goal, trust_scale)
    import cvxpy as cp
    pr.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    return pr.value, x.value, u.value


@pytest.mark.parametrize("alpha", [0.1, 0.5])
def test_subproblem_matches_cvxpy_over_several_iterations(small, initial, alpha):
    """alpha M <= 1 (M = 9 here) assembles the CVaR without its slacks (their minimum is 0); 0.5 keeps them."""
    # a tight Clarabel tolerance on both sides: the comparison is of the assembly, not of stopping rules
    o = RefineOptions.from_overrides({"progress": False, "objective": {"alpha": alpha}, "solver": {"tolerance": 1e-9},
                                      "step": {"curvature": "none"}})  # the paper's subproblem, as CVXPY writes it
    prob = RefineProblem(small, load_model(), load_conformal(), initial.substeps, o)
    assert prob.sub.L.cvar_slacks == (alpha * prob.M > 1)
    xbar, ubar = np.array(initial.states), np.array(initial.controls)
    goal = prob.goal_for(xbar[-1])
    trust_scale = 0.5
    for it in range(3):
        lin = prob.fns.linearize(xbar, ubar, prob.n, prob.disturbances)
        A, b = prob.sub.assemble(lin, xbar, ubar, np.asarray(small.start), goal, trust_scale)
        ours = prob.sub.solve(A, b)
        val, xc, uc = _cvxpy_solve(prob, lin, xbar, ubar, goal, trust_scale)
        assert ours.solved
        assert ours.objective == pytest.approx(val, rel=1e-8, abs=1e-8)
        np.testing.assert_allclose(ours.u, uc, atol=1e-6)
        xbar, ubar = ours.x, ours.u  # next iterate of a real run


def test_a_subproblem_that_fails_without_refinement_is_solved_again_with_it(small, initial):
    """Clarabel runs without iterative refinement (RefineOptions.solver.refinement); a solve that does not succeed
    that way is repeated with it, and gives the same solution as a solver that refines from the start."""
    xbar, ubar = np.array(initial.states), np.array(initial.controls)
    plain = RefineProblem(small, load_model(), load_conformal(), initial.substeps, RefineOptions(progress=False))
    assert not plain.sub.settings.iterative_refinement_enable
    goal = plain.goal_for(xbar[-1])
    lin = plain.fns.linearize(xbar, ubar, plain.n, plain.disturbances)
    A, b = plain.sub.assemble(lin, xbar, ubar, np.asarray(small.start), goal, 0.5)

    class Failing:  # stands in for the cheap solver: one solve that ends without a solution
        def solve(self):
            class Sol:
                status, x, iterations = "InsufficientProgress", np.zeros(plain.sub.L.n), 0
            return Sol()

        def update(self, **data):
            pass

    plain.sub._solver = Failing()
    retried = plain.sub.solve(A, b)
    assert retried.solved and plain.sub.refinement_retries == 1
    refined = RefineProblem(small, load_model(), load_conformal(), initial.substeps,
                            RefineOptions.from_overrides({"progress": False, "solver": {"refinement": True}}))
    assert refined.sub.settings.iterative_refinement_enable
    direct = refined.sub.solve(A, b)
    assert retried.objective == pytest.approx(direct.objective, rel=1e-9)
    assert refined.sub.refinement_retries == 0


def test_accepted_steps_never_increase_the_penalised_cost(refined):
    costs = [e.cost for e in refined.log]
    assert all(b <= a + 1e-9 for a, b in zip([refined.initial_cost] + costs, costs))
    assert any(e.accepted for e in refined.log)
    assert refined.cost < refined.initial_cost


def test_result_follows_true_dynamics_bounds_and_sdf(small, refined):
    assert refined.status == "converged", [(e.iteration, e.cost, e.trust) for e in refined.log[-5:]]
    assert refined.max_defect <= 1e-6                   # per-edge defect of the optimised knots
    assert refined.metrics["resim_deviation"] <= 1e-4   # drift of the re-simulated chain from them
    u = refined.controls
    assert np.all(u[:, 0] >= -0.2 - 1e-9) and np.all(u[:, 0] <= 0.5 + 1e-9)
    assert np.all(u[:, 1] >= -1.0 - 1e-9) and np.all(u[:, 1] <= 1.0 + 1e-9)
    d = small.sdf(refined.states[:, :2])
    assert np.all(d >= refined.options["objective"]["d_safe"] - 1e-4)
    assert small.is_valid(refined.dense[:, 1:3]).all()


def test_risk_weight_lowers_cvar_of_a_risky_start(small, initial):
    o0 = RefineOptions.from_overrides({"progress": False, "objective": {"w_risk": 0.0}, "stop": {"max_iterations": 25}})
    o1 = o0.replace(objective={"w_risk": 20.0})
    r0 = refine_scp(small, initial.states, initial.controls, initial.substeps, options=o0)
    r1 = refine_scp(small, initial.states, initial.controls, initial.substeps, options=o1)
    prob = RefineProblem(small, load_model(), load_conformal(), initial.substeps, o1)
    start_cvar = np.sum(prob.cvar(prob.fns.evaluate(np.array(initial.states), np.array(initial.controls), prob.n,
                                                    prob.disturbances).R))
    assert r1.metrics["riskmap_cvar_sum"] < start_cvar
    assert r1.metrics["riskmap_cvar_sum"] < r0.metrics["riskmap_cvar_sum"]


def test_solver_failure_is_a_status_not_a_crash(small, initial, monkeypatch):
    from riskplan.refine import subproblem
    real = subproblem.ConvexSubproblem.solve

    def failing(self, A, b):
        sol = real(self, A, b)
        return subproblem.SubproblemSolution(**{**sol.__dict__, "status": "NumericalError", "solved": False})

    monkeypatch.setattr(subproblem.ConvexSubproblem, "solve", failing)
    r = refine_scp(small, initial.states, initial.controls, initial.substeps, options=RefineOptions(progress=False))
    assert r.status == "solver_NumericalError" and not r.converged
    np.testing.assert_allclose(r.controls, initial.controls)  # the last accepted iterate: the start


def test_ipopt_hessian_matches_finite_differences_of_the_lagrangian_gradient(small, initial):
    """The exact Hessian handed to Ipopt (JAX blocks for dynamics and risk, SDF, effort, arc length) against
    central differences of sigma grad(objective) + J(z)^T lambda, for random multipliers."""
    from riskplan.refine.ipopt_ref import _Nlp
    from riskplan.refine.scp import setup
    prob, x0, u0 = setup(small, initial.states, initial.controls, initial.substeps,
                         options=RefineOptions(progress=False))
    nlp = _Nlp(prob, prob.goal_for(x0[-1]), np.array(small.start, dtype=float))
    L, rng = nlp.L, np.random.default_rng(7)
    z = np.zeros(L.n)
    z[L.x:L.u], z[L.u:L.var] = x0.ravel(), u0.ravel()
    lam, sigma = rng.normal(size=nlp.m), 0.7

    def lagrangian_gradient(zz):
        J = np.zeros((nlp.m, L.n))
        J[nlp.rows, nlp.cols] = nlp.jacobian(zz)
        return sigma * nlp.gradient(zz) + J.T @ lam

    H = np.zeros((L.n, L.n))
    H[nlp.hrows, nlp.hcols] = nlp.hessian(z, lam, sigma)
    assert np.all(nlp.hrows >= nlp.hcols)  # Ipopt wants the lower triangle
    H = H + np.tril(H, -1).T
    for _ in range(3):
        d = np.zeros(L.n)
        d[L.x:L.var] = rng.normal(size=L.var - L.x) * 1e-5
        fd = (lagrangian_gradient(z + d) - lagrangian_gradient(z - d)) / 2
        np.testing.assert_allclose(H @ d, fd, atol=1e-9 + 1e-5 * np.abs(fd).max())


def test_ipopt_solves_the_same_problem(small, initial, refined):
    from riskplan.refine.ipopt_ref import refine_ipopt
    r = refine_ipopt(small, initial.states, initial.controls, initial.substeps, options=RefineOptions(progress=False),
                     max_iter=200)
    # exact second derivatives: Ipopt converges to its own tolerance, dynamically feasible
    assert r.status == "converged", r.status
    assert r.timings["ipopt_iterations"] > 0
    assert r.max_defect <= 1e-6
    # a feasible plan: in the free space, in the goal region, the SDF rows held at the knots
    assert small.is_valid(r.dense[:, 1:3]).all() and small.in_goal(r.states[-1])
    assert np.all(small.sdf(r.states[:, :2]) >= r.options["objective"]["d_safe"] - 1e-6)
    # a local optimum of the same objective, near SCP's (measured 1.3% apart here; the benchmark reports the gap)
    assert r.cost == pytest.approx(refined.cost, rel=0.02)


def test_a_warm_refinement_after_a_replan_starts_from_the_last_one(small, initial):
    """refine_scp(warm=, advance=): the previous refinement past the committed prefix, re-attached to the new
    start, refined on the new map; a cold refinement, with the reason, when that start meets the new map."""
    o = RefineOptions.from_overrides({"progress": False, "stop": {"max_iterations": 80}})
    first = refine_scp(small, initial.states, initial.controls, initial.substeps, options=o)
    assert first.converged
    d = np.asarray(first.dense)
    i = len(d) // 3
    t, x = float(d[i, 0]), d[i, 1:]
    doc = small.to_dict()
    doc["start"] = x.tolist()
    doc["obstacles"].append({"circle": {"center": [3.7, 0.3], "radius": 0.15}, "sigma": 0.05})  # off the path
    moved = riskplan.scenario_from_dict(doc, source="moved")
    cold_start = plan_aorrt(moved, max_iterations=3000, time_limit=60.0, seed=1, risk_weight=0.0)
    assert cold_start.has_solution
    args = (moved, cold_start.states, cold_start.controls, cold_start.substeps)
    cold = refine_scp(*args, options=o)
    warm = refine_scp(*args, options=o, warm=first, advance=t)
    assert warm.metrics["warm_start"] == "warm"
    assert len(warm.log) < len(cold.log)
    assert warm.cost <= cold.cost * 1.005
    np.testing.assert_allclose(warm.states[0], x, atol=1e-12)          # re-attached to the new start
    assert moved.is_valid(np.asarray(warm.dense)[:, 1:3]).all()
    # a rock dropped across the rest of the old plan: the warm start would meet it, so the refinement is cold
    ahead = d[(i + len(d)) // 2, 1:3]
    doc["obstacles"].append({"circle": {"center": ahead.tolist(), "radius": 0.1}, "sigma": 0.02})
    blocked = riskplan.scenario_from_dict(doc, source="blocked")
    again = plan_aorrt(blocked, max_iterations=3000, time_limit=60.0, seed=1, risk_weight=0.0)
    assert again.has_solution
    r = refine_scp(blocked, again.states, again.controls, again.substeps, options=o, warm=first, advance=t)
    assert r.metrics["warm_start"].startswith("cold: the previous plan's rest meets the new map")
    assert blocked.is_valid(np.asarray(r.dense)[:, 1:3]).all()
