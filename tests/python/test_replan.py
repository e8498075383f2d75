"""AO-RRT that replans, from Python: the Replanner over the kept C++ tree, the on-board planning service and its
client, and the one-shot tool's iteration budget. Every kept edge after a map update is re-tracked here, on a
problem built afresh from the new map (and the JAX twin for a sample), independently of the planner's own
incremental re-check."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import riskplan
from riskplan import _core
from riskplan.dynamics import default_conformal_path, default_model_path, load_conformal, load_model
from riskplan.planning import aorrt_options, build_problem
from riskplan.planning.replan import Replanner
from riskplan.planning.service import PlannerService, onboard_tool
from riskplan.scenario.generate import obstacles_near_route

OPTIONS = dict(max_iterations=3000, time_limit=600.0, seed=1, risk_weight=50.0, alpha=0.01)


@pytest.fixture(scope="module")
def corridor():
    return riskplan.load_scenario("corridor")


@pytest.fixture(scope="module")
def replanned(corridor):
    """A first plan, the rover 1 m along it, two new rocks near the rest of the route, then 1000 more iterations."""
    r = Replanner(corridor, aorrt_options(**OPTIONS))
    first = r.plan()
    assert first.has_solution
    d = np.asarray(first.dense)
    i = int(np.searchsorted(np.r_[0, np.cumsum(np.hypot(np.diff(d[:, 1]), np.diff(d[:, 2])))], 1.0))
    advance = r.advance(d[i, 1:], d[i, 0])
    doc = obstacles_near_route(corridor, d[i:, 1:3], 2, seed=4)
    doc["start"] = d[i, 1:].tolist()
    moved = riskplan.scenario_from_dict(doc)
    assert len(moved.obstacles) == len(corridor.obstacles) + 2
    update = r.update(moved)
    kept = r.current()
    grown = r.plan(1000)
    return r, first, moved, advance, update, kept, grown


def _retrack(replanner: Replanner, scenario):
    """(valid, cvar) of every non-root node's edge, on a problem built afresh from ``scenario``."""
    p = replanner._planner
    nodes, parents = np.asarray(p.tree_nodes()), np.asarray(p.tree_parents())
    controls, substeps = np.asarray(p.tree_controls()), np.asarray(p.tree_substeps())
    doc = scenario.to_dict()
    doc["start"] = nodes[0, :5].tolist()
    fresh = build_problem(riskplan.scenario_from_dict(doc))
    o = replanner.options
    margin = min(o.clearance_margin, float(scenario.sdf(nodes[:1, :2])[0]))
    ev = _core.EdgeEvaluator(fresh, o.control, o.alpha, margin)
    out = []
    for i in range(1, len(nodes)):
        ok, ref = ev.reference(nodes[parents[i], :5], controls[i], int(substeps[i]))
        ref = np.asarray(ref)
        ens = ev.track(ref, controls[i]) if ok else None
        out.append((ok and np.allclose(ref[-1], nodes[i, :5], atol=1e-12), ens.cvar if ens is not None else np.nan,
                    ref))
    return out


def test_advance_keeps_the_subtree_of_the_knot_and_the_update_reports(replanned):
    r, first, moved, advance, update, kept, grown = replanned
    assert advance["reconnected"] and advance["kept"] > 1
    assert advance["kept"] + advance["dropped"] == first.stats["nodes"]
    assert update["kept"] + update["dropped"] == advance["kept"] and update["rechecked"] >= update["recosted"] > 0
    assert np.allclose(r.start, moved.start) and np.allclose(kept.states[0], moved.start)
    s = grown.stats
    assert s["kept_nodes"] == advance["kept"] and s["dropped_nodes"] == advance["dropped"] + update["dropped"]
    assert s["rechecked_edges"] == update["rechecked"] and s["recosted_edges"] == update["recosted"]
    assert grown.has_solution and (not kept.has_solution or grown.cost <= kept.cost)
    assert [rep["op"] for rep in r.reports] == ["advance", "update"]


def test_every_kept_edge_is_collision_free_and_costed_on_the_new_map(replanned):
    """The independent check: each kept edge re-simulated from its parent on a problem built from the new map
    is valid with the clearance margin, ends at its node, and its CVaR is the one its cost holds."""
    r, first, moved, advance, update, kept, grown = replanned
    p = r._planner
    edge_costs = np.asarray(p.tree_edge_costs())
    controls, substeps = np.asarray(p.tree_controls()), np.asarray(p.tree_substeps())
    dt = load_model().rover.dt
    effort = np.asarray(_core.control_effort(r.options.control, controls[1:], substeps[1:] * dt))
    retracked = _retrack(r, moved)
    assert all(ok for ok, _, _ in retracked), "a kept edge meets an obstacle of the new map"
    for ok, _, ref in retracked:  # and keeps the margin, on the scenario's own signed distance
        assert np.all(moved.sdf(ref[1:, :2]) >= min(r.options.clearance_margin, float(moved.sdf(ref[:1, :2])[0])) - 1e-9)
    cvar = np.array([c for _, c, _ in retracked])
    expected = effort + r.options.time_weight * substeps[1:] * dt + r.options.risk_weight * cvar
    np.testing.assert_allclose(edge_costs[1:], expected, rtol=1e-12, atol=1e-12)
    nodes, parents = np.asarray(p.tree_nodes()), np.asarray(p.tree_parents())
    np.testing.assert_allclose(nodes[1:, 5], nodes[parents[1:], 5] + edge_costs[1:], rtol=1e-9)


def test_the_jax_twin_agrees_on_a_sample_of_kept_edges(replanned):
    from riskplan.dynamics import model_jax as mj
    from riskplan.planning import edge_jax as ej

    r, first, moved, *_ = replanned
    p = r._planner
    nodes, parents = np.asarray(p.tree_nodes()), np.asarray(p.tree_parents())
    controls, substeps = np.asarray(p.tree_controls()), np.asarray(p.tree_substeps())
    edge = ej.JaxEdge(mj.JaxRover.from_model(load_model()), r.options.control)
    W = np.asarray(load_conformal().grid)
    dt = load_model().rover.dt
    for i in [k for k in range(1, len(nodes)) if substeps[k] == 12][:5]:  # one compilation
        ref, tracked = edge.track_ensemble(nodes[parents[i], :5], controls[i], W, 12)
        np.testing.assert_allclose(np.asarray(ref)[-1], nodes[i, :5], atol=1e-9)
        f = moved.risk_sdf(np.asarray(tracked)[:, 1:, :2].reshape(-1, 2), r.options.alpha).reshape(len(W), 12)
        v = np.sum(np.maximum(0.0, -f), axis=1) * dt
        assert _core.empirical_cvar(v, r.options.alpha) == pytest.approx(
            (p.tree_edge_costs()[i] - float(_core.control_effort(r.options.control, controls[i:i + 1], [12 * dt])[0])
             - r.options.time_weight * 12 * dt) / r.options.risk_weight, rel=1e-7, abs=1e-12)


def test_the_same_plan_on_one_and_two_threads(corridor):
    a = Replanner(corridor, aorrt_options(**OPTIONS, threads=1)).plan(1500)
    b = Replanner(corridor, aorrt_options(**OPTIONS, threads=2)).plan(1500)
    assert a.cost == b.cost and np.array_equal(a.states, b.states)


def test_replanner_refuses_another_problem(corridor):
    r = Replanner(corridor, aorrt_options(**OPTIONS))
    other = riskplan.load_scenario("paper")
    with pytest.raises(riskplan.RiskplanError, match="workspace"):
        r.update(other)
    with pytest.raises(riskplan.RiskplanError, match="iterations"):
        r.plan(0)


def test_the_service_keeps_its_tree_and_answers_bad_requests(corridor):
    with PlannerService(corridor, aorrt_options(**OPTIONS)) as svc:
        first = svc.plan(iterations=2000)
        assert first["status"] == "solved" and first["ok"] and "request_s" in first["timings"]
        dense = np.asarray(first["dense"])
        report = svc.advance(dense[20, 1:], dense[20, 0])
        assert report["reconnected"] and report["has_solution"]
        doc = obstacles_near_route(corridor, dense[20:, 1:3], 1, seed=3)
        update = svc.update(riskplan.scenario_from_dict(doc))
        assert update["kept"] >= 1
        with pytest.raises(riskplan.RiskplanError, match="request: op"):
            svc.request("fly")
        second = svc.plan(iterations=500)
        assert second["stats"]["kept_nodes"] == report["kept"]
        assert np.allclose(second["states"][0], dense[20, 1:])
        stats = svc.stats()
        assert stats["errors"] == 1 and stats["requests"] == 6


def test_the_service_keeps_the_risk_budget_and_stays_up():
    """riskplan_plan --serve --risk-budget 1e-9 on the paper scenario, as a new user tried it: the plan answer says
    over_risk_budget with nav2's NO_VALID_PATH (it once said solved), the service stays up, and the next request
    under a normal budget of its own is solved; the service's stats carry its budget."""
    paper = riskplan.load_scenario("paper")
    with PlannerService(paper, aorrt_options(**OPTIONS), risk_budget=1e-9) as svc:
        strict = svc.plan(iterations=3000)
        assert strict["metrics"]["collision_probability"] > 1e-9
        assert strict["status"] == "over_risk_budget" and strict["nav2_error"] == "NO_VALID_PATH"
        assert strict["nav2_error_code"] == 208 and strict["risk_budget"] == 1e-9
        relaxed = svc.plan(iterations=100, risk_budget=1.0)
        assert relaxed["status"] == "solved" and relaxed["nav2_error_code"] == 0
        assert svc.stats()["risk_budget"] == 1e-9


def test_the_service_stops_cleanly_at_the_end_of_input(tmp_path, corridor):
    from riskplan.files import write_json_atomic

    scen = write_json_atomic(tmp_path / "s.json", corridor.to_dict())
    requests = '{"op": "stats"}\nthis is not json\n\n{"op": "plan", "iterations": 300}\n'
    proc = subprocess.run([str(onboard_tool()), "--serve", "--scenario", str(scen), "--model", str(default_model_path()),
                           "--conformal", str(default_conformal_path())], input=requests, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    answers = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(answers) == 3 and answers[0]["op"] == "stats" and "not valid JSON" in answers[1]["error"]
    assert answers[2]["op"] == "plan" and answers[2]["stats"]["iterations"] == 300


def test_the_one_shot_tools_iteration_budget_lifts_its_time_limit(tmp_path):
    from riskplan.files import write_json_atomic

    scen = write_json_atomic(tmp_path / "s.json", riskplan.load_scenario("paper").to_dict())
    out = tmp_path / "t.json"
    proc = subprocess.run([str(onboard_tool()), "--scenario", str(scen), "--model", str(default_model_path()),
                           "--conformal", str(default_conformal_path()), "--max-iterations", "2000", "--threads", "1",
                           "--risk-budget", "1", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    aorrt = doc["stages"]["aorrt"]
    assert aorrt["stats"]["iterations"] == 2000 and aorrt["options"]["time_limit"] == 300.0
    assert aorrt["options"]["threads"] == 1


@pytest.mark.parametrize("where", ["inside the first edge", "at a knot", "inside a later edge"])
def test_the_one_cut_rule_is_the_cpp_replays(corridor, where):
    """Trajectory.after (the drive's and the SCP warm start's cut) gives the control path that AoRrtPlanner.advance
    replays from a state off the path: the same held commands and substeps, edge for edge."""
    r = Replanner(corridor, aorrt_options(**OPTIONS))
    first = r.plan()
    assert first.has_solution and first.trajectory.edges >= 3
    n, dt = np.asarray(first.substeps), first.trajectory.dt
    t = {"inside the first edge": (n[0] // 2) * dt, "at a knot": n[0] * dt,
         "inside a later edge": (n[0] + n[1] + n[2] // 2) * dt}[where]
    rest = first.trajectory.after(t)
    x = np.asarray(first.dense[int(round(t / dt)), 1:], dtype=float) + [0.0, 0.01, 0.0, 0.0, 0.0]  # 1 cm off
    report = r.advance(x, t)
    assert not report["reconnected"] and report["seeded"] == rest.edges
    replayed = r.current()
    assert replayed.has_solution
    np.testing.assert_array_equal(replayed.controls, rest.controls)
    np.testing.assert_array_equal(replayed.substeps, rest.substeps)
    # the cut itself: the rest starts at the nominal state at t and ends where the plan ends
    np.testing.assert_allclose(rest.states[0], first.dense[int(round(t / dt)), 1:], atol=1e-12)
    np.testing.assert_allclose(rest.dense[-1, 1:], first.dense[-1, 1:], atol=1e-12)
    assert int(np.sum(rest.substeps)) == int(np.sum(n)) - int(round(t / dt))
