"""SCP with block quasi-Newton curvature (RefineOptions.step.curvature = "bfgs"): the Lagrangian gradient's secant
matches the exact Hessian blocks (JAX forward-over-reverse), the damped BFGS update keeps the secant
condition and positive definiteness, the curvature term enters the subproblem as written (zero at zbar, the
same solution when H = 0) and the loop keeps SCP's guarantees."""

from __future__ import annotations

import numpy as np
import pytest

from riskplan.dynamics import load_conformal, load_model
from riskplan.refine import RefineOptions, refine_scp
from riskplan.refine.curvature import BlockBfgs, lagrangian_gradient
from riskplan.refine.scp import RefineProblem

from test_scp import initial, small  # noqa: F401 - the same module-scoped fixtures: the small map, its AO-RRT start


def _options(curvature="bfgs", max_iterations=60) -> RefineOptions:
    return RefineOptions.from_overrides({"progress": False, "step": {"curvature": curvature},
                                         "stop": {"max_iterations": max_iterations}})


def _problem(small, initial):
    return RefineProblem(small, load_model(), load_conformal(), initial.substeps, _options())


def test_lagrangian_gradient_secant_matches_the_exact_hessian_blocks(small, initial):
    """(grad l(z + d) - grad l(z - d)) / 2 = H d, H the exact Hessian of -y.f + sum mu R - lam h per edge."""
    prob = _problem(small, initial)
    K, M = prob.K, prob.M
    rng = np.random.default_rng(3)
    y, mu, lam = rng.normal(size=(K, 5)), rng.uniform(0, 2, size=(K, M)), rng.uniform(0, 2, size=K + 1)
    x, u = np.array(initial.states), np.array(initial.controls)
    H = np.array(prob.fns.hessian_blocks(x, u, prob.n, prob.disturbances, -y, mu))
    H[:, :2, :2] -= lam[:K, None, None] * prob.fns.sdf_hessian(x)[:K]
    for _ in range(3):
        d = rng.normal(size=(K, 7)) * 1e-5
        xp, xm, up, um = x.copy(), x.copy(), u + d[:, 5:], u - d[:, 5:]
        xp[:-1] += d[:, :5]
        xm[:-1] -= d[:, :5]
        gp = lagrangian_gradient(prob.fns.linearize(xp, up, prob.n, prob.disturbances), (y, mu, lam))
        gm = lagrangian_gradient(prob.fns.linearize(xm, um, prob.n, prob.disturbances), (y, mu, lam))
        fd = (gp - gm) / 2
        Hd = np.einsum("kij,kj->ki", H, d)
        np.testing.assert_allclose(Hd, fd, atol=1e-9 + 1e-4 * np.abs(fd).max())


def test_active_hessian_equals_the_full_one_where_one_disturbance_carries_the_weight(small, initial):
    """hessian_blocks(active_only=True): the risk rows at each edge's most-weighted disturbance, with the edge's
    total weight; equal to the full Hessian when that disturbance is the only one weighted (alpha M <= 1)."""
    prob = _problem(small, initial)
    K, M = prob.K, prob.M
    rng = np.random.default_rng(11)
    x, u = np.array(initial.states), np.array(initial.controls)
    y = rng.normal(size=(K, 5))
    mu = np.zeros((K, M))
    mu[np.arange(K), rng.integers(0, M, K)] = rng.uniform(0.5, 3.0, K)
    full = prob.fns.hessian_blocks(x, u, prob.n, prob.disturbances, y, mu)
    active = prob.fns.hessian_blocks(x, u, prob.n, prob.disturbances, y, mu, active_only=True)
    np.testing.assert_allclose(active, full, atol=1e-9 * np.abs(full).max())
    assert np.abs(full).max() > 0
    # with the weight spread over two disturbances the active form differs: it is a model, not the Hessian
    spread = mu.copy()
    spread[np.arange(K), (mu.argmax(axis=1) + 1) % M] = 0.5 * mu.max(axis=1)
    spread[np.arange(K), mu.argmax(axis=1)] *= 0.5
    a2 = prob.fns.hessian_blocks(x, u, prob.n, prob.disturbances, y, spread, active_only=True)
    f2 = prob.fns.hessian_blocks(x, u, prob.n, prob.disturbances, y, spread)
    assert np.abs(a2 - f2).max() > 1e-6 * np.abs(f2).max()


def test_block_bfgs_keeps_the_secant_condition_and_positive_definiteness():
    rng = np.random.default_rng(1)
    bfgs = BlockBfgs(3)
    true = np.stack([np.diag(rng.uniform(0.5, 5.0, 7)) for _ in range(3)])
    for _ in range(20):
        s = rng.normal(size=(3, 7))
        y = np.einsum("kij,kj->ki", true, s)
        bfgs.update(s, y)
        np.testing.assert_allclose(np.einsum("kij,kj->ki", bfgs.H, s), y, rtol=1e-8, atol=1e-10)  # secant
    for k in range(3):
        assert np.all(np.linalg.eigvalsh(bfgs.H[k]) > 0)
    # a pair of negative curvature is damped, not taken: H stays positive definite
    s = rng.normal(size=(3, 7))
    bfgs.update(s, -s)
    for k in range(3):
        assert np.all(np.linalg.eigvalsh(bfgs.H[k]) > 0)
    # a block waits at zero until its first pair of positive curvature
    fresh = BlockBfgs(1)
    fresh.update(s[:1], -s[:1])
    assert not np.any(fresh.H)
    fresh.update(s[:1], 2 * s[:1])
    np.testing.assert_allclose(fresh.H[0], 2 * np.eye(7))


def test_curvature_term_enters_the_subproblem_as_written(small, initial):
    """objective(z) = paper objective(z) + sum_k 1/2 (z_k - zbar_k)' H_k (z_k - zbar_k); H = 0 solves as the paper."""
    xbar, ubar = np.array(initial.states), np.array(initial.controls)
    curved = _problem(small, initial)
    paper = RefineProblem(small, load_model(), load_conformal(), initial.substeps, _options("none"))
    rng = np.random.default_rng(5)
    K = curved.K
    G = rng.normal(size=(K, 7, 7))
    H = np.einsum("kij,klj->kil", G, G)
    curved.sub.set_curvature(H, xbar, ubar)
    idx = curved.sub.block_indices()
    z = rng.normal(size=curved.sub.L.n)
    zbar_blocks = np.concatenate([xbar[:-1], ubar], axis=1)
    dz = z[idx] - zbar_blocks
    expected = paper.sub.objective(z) + 0.5 * np.einsum("ki,kij,kj->", dz, H, dz)
    assert curved.sub.objective(z) == pytest.approx(expected, rel=1e-10)
    # with H = 0 the curvature subproblem is the paper's
    curved.sub.set_curvature(np.zeros((K, 7, 7)), xbar, ubar)
    goal = paper.goal_for(xbar[-1])
    lin = paper.fns.linearize(xbar, ubar, paper.n, paper.disturbances)
    a = paper.sub.solve(*paper.sub.assemble(lin, xbar, ubar, np.asarray(small.start), goal, 0.5))
    b = curved.sub.solve(*curved.sub.assemble(lin, xbar, ubar, np.asarray(small.start), goal, 0.5))
    assert a.solved and b.solved
    assert b.objective == pytest.approx(a.objective, rel=1e-6)
    np.testing.assert_allclose(b.u, a.u, atol=1e-4)
    with pytest.raises(ValueError, match="expected H"):
        curved.sub.set_curvature(np.zeros((K, 6, 6)), xbar, ubar)
    with pytest.raises(ValueError, match="curvature 'bfgs'"):
        paper.sub.set_curvature(H, xbar, ubar)


def test_bfgs_loop_keeps_the_scp_guarantees(small, initial):
    r = refine_scp(small, initial.states, initial.controls, initial.substeps,
                   options=_options(max_iterations=80))
    paper = refine_scp(small, initial.states, initial.controls, initial.substeps,
                       options=_options("none", max_iterations=80))
    costs = [e.cost for e in r.log]
    assert all(b <= a + 1e-9 for a, b in zip([r.initial_cost] + costs, costs))
    assert r.status == "converged" and r.max_defect <= 1e-6
    assert r.metrics["resim_deviation"] <= 1e-4
    assert r.cost <= paper.cost * 1.01  # a local optimum of the same problem, no worse than the paper's step
    assert small.is_valid(r.dense[:, 1:3]).all()


def test_a_subproblem_that_fails_with_curvature_is_solved_again_without_it(small, initial, monkeypatch):
    from riskplan.refine import subproblem
    real = subproblem.ConvexSubproblem.solve

    def failing_with_curvature(self, A, b):
        sol = real(self, A, b)
        if self.constant != 0.0:  # the curvature term is on
            return subproblem.SubproblemSolution(**{**sol.__dict__, "status": "NumericalError", "solved": False})
        return sol

    monkeypatch.setattr(subproblem.ConvexSubproblem, "solve", failing_with_curvature)
    r = refine_scp(small, initial.states, initial.controls, initial.substeps,
                   options=_options(max_iterations=6))
    assert not r.status.startswith("solver_")
    assert r.metrics["curvature_resets"] >= 1
    assert r.cost < r.initial_cost


def test_unknown_curvature_is_refused():
    with pytest.raises(ValueError, match="curvature must be one of"):
        _options("newton")
    with pytest.raises(ValueError, match="curvature_refresh must be in"):
        RefineOptions.from_overrides({"step": {"curvature": "bfgs", "curvature_refresh": -1}})
