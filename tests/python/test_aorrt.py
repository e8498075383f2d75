"""Risk-aware AO-RRT: determinism, edges that re-simulate, a collision-free
path into the goal region, a non-increasing cost trace, the CVaR estimator,
risk awareness, and a clean "no solution" on an impossible problem."""

from __future__ import annotations

import numpy as np
import pytest

import riskplan
from riskplan import _core
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics import model_jax as mj
from riskplan.planning import build_problem, plan_aorrt
from riskplan.planning import edge_jax as ej


@pytest.fixture(scope="module")
def paper():
    return riskplan.load_scenario("paper")


@pytest.fixture(scope="module")
def paper_plan(paper):
    return plan_aorrt(paper, max_iterations=2500, time_limit=60.0, seed=7)


def test_seed_replay_gives_identical_tree_and_path(paper):
    a, pa, _ = plan_aorrt(paper, max_iterations=600, time_limit=60.0, seed=11, return_planner=True)
    b, pb, _ = plan_aorrt(paper, max_iterations=600, time_limit=60.0, seed=11, return_planner=True)
    np.testing.assert_array_equal(pa.tree_nodes(), pb.tree_nodes())
    np.testing.assert_array_equal(pa.tree_parents(), pb.tree_parents())
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.controls, b.controls)
    c = plan_aorrt(paper, max_iterations=600, time_limit=60.0, seed=12)
    assert c.stats["nodes"] != a.stats["nodes"] or not np.array_equal(c.states, a.states)


def test_path_reaches_goal_and_is_collision_free(paper, paper_plan):
    p = paper_plan
    assert p.status == "solved" and p.has_solution
    np.testing.assert_array_equal(p.states[0], paper.start)
    assert np.linalg.norm(p.states[-1, :2] - paper.goal[:2]) <= paper.goal_tolerance_position
    assert paper.is_valid(p.dense[:, 1:3]).all()
    assert p.states.shape == (len(p.controls) + 1, 5) and p.dense.shape == (int(p.substeps.sum()) + 1, 6)
    assert np.all(p.controls[:, 0] >= -0.2 - 1e-12) and np.all(p.controls[:, 0] <= 0.5 + 1e-12)
    np.testing.assert_allclose(np.diff(p.dense[:, 0]), 0.05, atol=1e-12)


def test_every_edge_resimulates_independently(paper, paper_plan):
    """The stored knots and dense substeps equal an independent JAX rollout of each edge's control."""
    edge = ej.JaxEdge(mj.JaxRover.from_model(load_model()))
    p, row = paper_plan, 0
    for k in range(len(p.controls)):
        n = int(p.substeps[k])
        ref = np.asarray(edge.reference(p.states[k], p.controls[k], n))
        np.testing.assert_allclose(ref[-1], p.states[k + 1], atol=1e-9)
        np.testing.assert_allclose(ref, p.dense[row:row + n + 1, 1:], atol=1e-9)
        row += n


def test_edge_cost_and_cvar_recompute(paper, paper_plan):
    """Each edge's CVaR equals the CVaR of the independently tracked JAX ensemble."""
    p = paper_plan
    model, cset = load_model(), load_conformal()
    edge = ej.JaxEdge(mj.JaxRover.from_model(model))
    obs_sdf = _risk_sdf_fn(paper, p.options["alpha"])
    checked = 0
    for k in _edges_with_few_lengths(p.substeps, 4):
        n = int(p.substeps[k])
        checked += 1
        _, tracked = edge.track_ensemble(p.states[k], p.controls[k], np.asarray(cset.grid), n)
        tracked = np.asarray(tracked)
        viol = np.array([np.sum(np.maximum(0.0, -obs_sdf(tr[1:, :2]))) * 0.05 for tr in tracked])
        assert p.edge_cvar[k] == pytest.approx(_cvar_ru(viol, p.options["alpha"]), abs=1e-8)
        T = n * 0.05
        u = p.controls[k]
        expected = (u[0] ** 2 + 0.1 * u[1] ** 2) * T + 0.2 * T + p.options["risk_weight"] * p.edge_cvar[k]
        assert p.edge_cost[k] == pytest.approx(expected, abs=1e-9)
    assert checked >= 5
    assert p.cost == pytest.approx(p.edge_cost.sum(), rel=1e-12)


def _edges_with_few_lengths(substeps, n_lengths):
    """Edge indices whose substep counts are among the first n_lengths distinct ones (bounds JAX compiles)."""
    keep = []
    for n in substeps:
        if n not in keep and len(keep) < n_lengths:
            keep.append(n)
    return [k for k, n in enumerate(substeps) if n in keep]


def _risk_sdf_fn(scenario, alpha):
    return lambda pts: scenario.risk_sdf(pts, alpha)


def _cvar_ru(v, alpha):
    """Rockafellar-Uryasev: min over tau of tau + mean((v - tau)_+) / alpha (exact: tau at a sample)."""
    v = np.asarray(v, dtype=float)
    return min(t + np.mean(np.maximum(v - t, 0.0)) / alpha for t in np.concatenate([v, [0.0]]))


def test_cost_trace_is_non_increasing(paper_plan):
    t = paper_plan.trace
    assert len(t) >= 1
    assert np.all(np.diff(t[:, 2]) <= 1e-12) and np.all(np.diff(t[:, 0]) >= 0)
    assert t[-1, 2] == pytest.approx(paper_plan.cost)


@pytest.mark.parametrize("m", [1, 2, 5, 9, 10, 37])
@pytest.mark.parametrize("alpha", [0.05, 0.1, 0.25, 0.5, 0.73, 1.0])
def test_cvar_estimator_matches_rockafellar_uryasev(m, alpha):
    rng = np.random.default_rng(m * 100 + int(alpha * 100))
    v = rng.exponential(size=m) * (rng.random(m) > 0.3)
    assert _core.empirical_cvar(v, alpha) == pytest.approx(_cvar_ru(v, alpha), abs=1e-12)


def test_cvar_estimator_rejects_bad_input():
    with pytest.raises(ValueError, match="alpha"):
        _core.empirical_cvar(np.ones(3), 0.0)
    with pytest.raises(ValueError, match="at least 1"):
        _core.empirical_cvar(np.zeros(0), 0.1)


def _gap_scenario():
    """A straight corridor whose short route squeezes between two very uncertain boulders."""
    return riskplan.scenario_from_dict({
        "name": "gap", "workspace": [6.0, 4.0], "robot": {"radius": 0.2},
        "start": [0.5, 2.0, 0.0, 0.0, 0.0], "goal": [5.5, 2.0, 0.0, 0.0, 0.0],
        "goal_tolerance": {"position": 0.3},
        "obstacles": [{"circle": {"center": [3.0, 2.6], "radius": 0.25}, "sigma": 0.35},
                      {"circle": {"center": [3.0, 1.4], "radius": 0.25}, "sigma": 0.35}],
    })


def test_risk_weight_lowers_plan_cvar():
    s = _gap_scenario()
    neutral, aware = [], []
    for seed in (1, 2, 3):
        n = plan_aorrt(s, max_iterations=3000, time_limit=60.0, seed=seed, risk_weight=0.0)
        a = plan_aorrt(s, max_iterations=3000, time_limit=60.0, seed=seed, risk_weight=20.0)
        assert n.has_solution and a.has_solution
        neutral.append(_path_cvar(s, n))
        aware.append(a.metrics["cvar_sum"])
    assert np.median(aware) <= np.median(neutral)
    assert np.median(aware) < 0.5 * np.median(neutral) + 1e-9


def _path_cvar(scenario, plan):
    """Sum of edge CVaRs of a plan, evaluated after the fact (a risk-neutral plan does not compute them)."""
    problem = build_problem(scenario)
    ev = _core.EdgeEvaluator(problem, alpha=plan.options["alpha"])
    total = 0.0
    for k in range(len(plan.controls)):
        ok, ref = ev.reference(plan.states[k], plan.controls[k], int(plan.substeps[k]))
        assert ok
        total += ev.track(ref, plan.controls[k]).cvar
    return total


WALLED = {
    "name": "walled", "workspace": [6.0, 4.0], "robot": {"radius": 0.2},
    "start": [0.5, 2.0, 0.0, 0.0, 0.0], "goal": [5.5, 2.0, 0.0, 0.0, 0.0], "goal_tolerance": {"position": 0.2},
    "obstacles": [{"polygon": [[4.5, 0.0], [4.7, 0.0], [4.7, 4.0], [4.5, 4.0]], "sigma": 0.05}],
}


def test_walled_off_goal_ends_with_no_solution():
    s = riskplan.scenario_from_dict(WALLED)
    p = plan_aorrt(s, max_iterations=800, time_limit=300.0, seed=1)
    assert p.status == "no_solution" and not p.has_solution
    assert p.stats["iterations"] == 800  # the whole budget was searched
    assert p.states.shape == (1, 5) and p.metrics == {}


def test_time_limit_is_honoured():
    # the time limit itself is under test: a generous margin, since a loaded machine may deschedule the planner
    s = riskplan.scenario_from_dict(WALLED)
    p = plan_aorrt(s, time_limit=0.3, seed=1)
    assert p.status == "no_solution"
    assert 0.3 <= p.timings["total_s"] < 0.3 + 2.0
    assert p.stats["iterations"] > 0


def test_options_are_typed_and_validated():
    names = [f[0] for f in _core.AoRrtOptions.fields()]
    for required in ("time_limit", "max_iterations", "risk_weight", "alpha", "max_substeps", "goal_bias", "seed"):
        assert required in names
    with pytest.raises(riskplan.RiskplanError, match="alpha"):
        plan_aorrt(_gap_scenario(), alpha=1.5)
    with pytest.raises(riskplan.RiskplanError, match="unknown field 'speed'"):
        plan_aorrt(_gap_scenario(), speed=3)


def test_tracked_ensemble_parity_cpp_vs_jax(paper):
    problem = build_problem(paper)
    ev = _core.EdgeEvaluator(problem)
    edge = ej.JaxEdge(mj.JaxRover.from_model(load_model()))
    W = np.asarray(load_conformal().grid)
    rng = np.random.default_rng(5)
    for _ in range(4):
        x0 = np.array([rng.uniform(0.5, 2.0), rng.uniform(2.5, 3.5), rng.uniform(-1, 1), rng.uniform(0, 0.4),
                       rng.uniform(-0.5, 0.5)])
        u = np.array([rng.uniform(0.1, 0.5), rng.uniform(-1, 1)])
        ok, ref = ev.reference(x0, u, 12)
        assert ok
        tracked = ev.track(ref, u, keep_states=True).tracked.reshape(len(W), 13, 5)
        jref, jtracked = edge.track_ensemble(x0, u, W, 12)
        np.testing.assert_allclose(np.asarray(jref), ref, atol=1e-9)
        np.testing.assert_allclose(np.asarray(jtracked), tracked, atol=1e-9)
        spread = np.abs(tracked[:, -1, :2] - ref[-1, :2]).max()
        assert spread > 1e-3  # the ensemble really disperses
