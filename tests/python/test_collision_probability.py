"""metrics.collision_probability: the sustained set it takes its tracking
spread from, its formula recomputed here from the C++ rollouts, its file
rules, and its agreement with the Monte Carlo on plans of very different risk."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import riskplan
from riskplan import _core
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics.conformal import calibrate, default_conformal_path, parse_conformal, sustained_bounds
from riskplan.errors import RiskplanError
from riskplan.evaluation import monte_carlo
from riskplan.planning import plan_aorrt
from riskplan.planning.collision_probability import collision_probability
from riskplan.planning.control import DEFAULT_CONTROL


def _phi(x):
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


def test_sustained_set_bounds_the_persistent_error_not_the_noise():
    """Errors = a slow bias within +-0.05 + white noise of std 0.2: one sample's bound is the noise's (about
    0.2 * 1.96 + bias), the 1 s means' bound is the bias's, as long as windows do not straddle a gap."""
    rng = np.random.default_rng(3)
    t = np.arange(0, 400.0, 0.01)
    t = t[(t < 150) | (t > 150.37)]  # a gap: no window may straddle it
    bias = 0.05 * np.sin(2 * np.pi * t / 37.0)
    e = np.stack([bias + rng.normal(0, 0.2, len(t)), -bias + rng.normal(0, 0.1, len(t))], axis=1)
    c = calibrate(e, None, 0.95, (0.0, 0.0), t_cal=t)
    sv = c.sustained
    assert sv["window_s"] == 1.0 and sv["n_windows"] == 150 + 249  # whole windows on each side of the gap
    assert c.linear[1] > 0.35 and c.angular[1] > 0.18
    # means of 100 samples: noise std 0.02 / 0.01, so the bound is the bias plus a little
    assert 0.05 < sv["linear"][1] < 0.05 + 3 * 0.02 and 0.05 < sv["angular"][1] < 0.05 + 3 * 0.01
    assert sv["linear"][0] == pytest.approx(-sv["linear"][1])
    # too few whole windows for 95% (19 are needed): no sustained set rather than a made-up one
    assert sustained_bounds(e[:1500], t[:1500], 0.95, (0, 0)) == {}
    with pytest.raises(RiskplanError, match="shorter than the sample period"):
        sustained_bounds(e, t, 0.95, (0, 0), window_s=0.001)


def test_sustained_set_round_trips_and_the_reader_checks_it(tmp_path):
    c = load_conformal()
    assert c.sustained["window_s"] == 1.0 and c.sustained["n_windows"] >= 19
    # narrower than M on both axes (the premise of the tracking spread)
    assert np.ptp(c.sustained["linear"]) < 0.6 * np.ptp(c.linear)
    assert np.ptp(c.sustained["angular"]) < 0.6 * np.ptp(c.angular)
    path = c.save(tmp_path / "c.json")
    assert load_conformal(path).to_document() == c.to_document()
    doc = json.loads(default_conformal_path().read_text())
    for key, value, message in [("window_s", 0.0, r"sustained\.window_s: must be > 0"),
                                ("linear", [0.1, -0.1], r"sustained\.linear: expected \[min, max\]"),
                                ("extra", 1, r"sustained\.extra: unknown key")]:
        bad = json.loads(json.dumps(doc))
        bad["sustained"][key] = value
        with pytest.raises(RiskplanError, match=message):
            parse_conformal(bad, "bad.json")


def test_tracking_spread_is_the_sustained_set_else_the_whole_box():
    c = load_conformal()
    s = c.tracking_spread()
    assert tuple(s.linear) == tuple(c.sustained["linear"]) and s.window_s == 1.0
    assert tuple(s.center) == c.center and (s.n_linear, s.n_angular) == c.resolution
    doc = c.to_document()
    del doc["sustained"]
    old = parse_conformal(doc, "old.json")
    assert old.sustained == {}
    s_old = old.tracking_spread()
    assert tuple(s_old.linear) == c.linear and tuple(s_old.angular) == c.angular and s_old.window_s == 0.0


@pytest.fixture(scope="module")
def paper_plans():
    s = riskplan.load_scenario("paper")
    plans = {name: plan_aorrt(s, max_iterations=6000, time_limit=300.0, seed=seed, **opts)
             for name, seed, opts in [("neutral1", 1, {"risk_weight": 0.0}), ("neutral2", 2, {"risk_weight": 0.0}),
                                      ("aware", 1, {"risk_weight": 50.0, "alpha": 0.01})]}
    assert all(p.has_solution for p in plans.values())
    return s, plans


def test_formula_recomputed_from_the_tracked_nodes(paper_plans):
    """P = sum_m w_m (1 - prod_i Phi(c_mi / sigma_i)), with c_mi recomputed here from each node's closed-loop
    rollout (C++ track_reference) and the scenario's per-obstacle SDF."""
    s, plans = paper_plans
    model, conformal = load_model(), load_conformal()
    dense = plans["neutral1"].dense
    r = collision_probability(s, dense, model, conformal)
    assert r.weights.sum() == pytest.approx(1.0, abs=1e-12) and len(r.weights) == len(conformal.grid)
    total = 0.0
    for w, node, p_node, c_node in zip(r.weights, r.nodes, r.node_probability, r.clearance):
        x = np.asarray(_core.track_reference(model.rover_model(), DEFAULT_CONTROL, dense, node))
        c = s.sdf(x[:, :2], per_obstacle=True).min(axis=0)
        np.testing.assert_allclose(c_node, c, atol=1e-9)
        p = 1.0 - np.prod([_phi(ci / si) for ci, si in zip(c, s.sigmas)])
        assert p_node == pytest.approx(p, abs=1e-12)
        total += w * p
    assert r.probability == pytest.approx(total, abs=1e-12)
    assert r.worst == pytest.approx(r.node_probability.max()) and r.worst >= r.probability
    assert plans["neutral1"].metrics["collision_probability"] == pytest.approx(r.probability, abs=1e-12)


def test_agrees_with_the_monte_carlo_plan_by_plan(paper_plans):
    """The project's bound, max(0.02, 25%) of a rate within the Monte Carlo's 95% interval (400 runs),
    on a safe plan and two that thread the gap; R_traj ranks them the same way but overstates the risk by a
    factor of 4 or more."""
    s, plans = paper_plans
    seen = []
    for name, plan in plans.items():
        mc = monte_carlo(s, plan.dense, runs=400, seed=1)
        p = plan.metrics["collision_probability"]
        # within the bound of some rate the Monte Carlo's 95% interval admits (its sampling error is not the
        # prediction's)
        rate = float(np.clip(p, *mc.ci95))
        assert abs(p - rate) <= max(0.02, 0.25 * rate), (name, p, mc.collision_rate, mc.ci95)
        seen.append((p, mc.collision_rate))
    assert min(r for _, r in seen) < 0.02 and max(r for _, r in seen) > 0.04  # the set spans safe and unsafe plans


def test_every_stage_reports_it(tmp_path):
    r = riskplan.plan(riskplan.load_scenario("paper"), aorrt={"max_iterations": 3000, "time_limit": 300.0, "seed": 2},
                      refine={"stop": {"max_iterations": 5}, "progress": False})
    for stage in r.stages.values():
        m = stage.metrics
        assert 0.0 <= m["collision_probability"] <= m["collision_probability_worst"] <= 1.0
    doc = r.trajectory_document()
    assert doc["metrics"]["collision_probability"] == r.final.metrics["collision_probability"]


def _sweep_doc(points):
    return {"format": "riskplan.sweep/1", "config": {"mc_runs": 1000},
            "points": [{"risk_weight": w, "seed": s, "stage": "aorrt", "joint_collision_risk": r,
                        "collision_probability": p, "mc_collision_rate": mc} for w, s, r, p, mc in points]}


def test_reliability_summary_counts_what_the_goal_asks():
    from riskplan.evaluation.reliability import reliability_points, reliability_summary  # noqa: F401
    from riskplan.evaluation.reliability import ReliabilityPoint, within_goal

    assert list(within_goal([0.0, 0.5, 0.5, 0.03], [0.019, 0.41, 0.39, 0.0])) == [True, True, False, False]
    rows = [(0.9, 0.30, 0.31), (0.5, 0.12, 0.10), (0.2, 0.05, 0.2), (0.02, 0.005, 0.06), (0.001, 0.0001, 0.0)]
    pts = [ReliabilityPoint("f", f"p{i}", "aorrt", r, p, mc, 1000) for i, (r, p, mc) in enumerate(rows)]
    s = reliability_summary(pts)
    cp, rt = s["predictors"]["collision_probability"], s["predictors"]["R_traj"]
    assert s["plans"] == 5 and cp["within_goal"] == pytest.approx(3 / 5) and rt["within_goal"] == pytest.approx(2 / 5)
    assert cp["unsafe_low"] == ["f: p3 (aorrt)"] and rt["unsafe_low"] == []
    assert rt["spearman"] == pytest.approx(0.9) and cp["spearman"] == pytest.approx(0.9)
    assert sum(b["plans"] for b in cp["bins"]) == 5
    with pytest.raises(RiskplanError, match="at least 3"):
        reliability_summary(pts[:2])


def test_cli_reliability_writes_table_json_and_diagram(tmp_path):
    import subprocess
    import sys

    good = tmp_path / "sweep.json"
    good.write_text(json.dumps(_sweep_doc([(0, 1, 0.9, 0.2, 0.21), (5, 1, 0.1, 0.01, 0.012), (50, 1, 0.01, 0.0, 0.0),
                                           (50, 2, 0.02, 0.001, 0.0)])))
    old = tmp_path / "old.json"
    old.write_text(json.dumps({**_sweep_doc([]), "points": [{"risk_weight": 0, "seed": 1, "stage": "aorrt",
                                                             "joint_collision_risk": 0.5, "mc_collision_rate": 0.1}]}))
    run = lambda *a: subprocess.run([sys.executable, "-m", "riskplan.cli.main", "reliability", *map(str, a)],  # noqa: E731
                                    capture_output=True, text=True)
    proc = run(good, "--out", tmp_path / "r")
    assert proc.returncode == 0, proc.stderr
    line = next(l for l in proc.stdout.splitlines() if l.startswith("| collision_probability |"))
    assert "| 100% | 0 |" in line and "| R_traj |" in proc.stdout
    doc = json.loads((tmp_path / "r" / "reliability.json").read_text())
    assert doc["format"] == "riskplan.reliability/1" and len(doc["points"]) == 4
    assert (tmp_path / "r" / "reliability.png").stat().st_size > 10_000
    bad = run(old, "--out", tmp_path / "r2")
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert "old.json: no plan has both a Monte Carlo rate and a collision_probability" in bad.stderr
