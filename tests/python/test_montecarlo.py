"""Monte Carlo validation on the ground-truth simulator (a head start on the
experiment issue): Wilson intervals, determinism, a clear path never
collides, and a plan that squeezes past uncertain obstacles collides more
often than one that keeps its distance."""

from __future__ import annotations

import numpy as np
import pytest

import riskplan
from riskplan.evaluation import monte_carlo, wilson_interval


@pytest.mark.parametrize("k,n,lo,hi", [(0, 10, 0.0, 0.27753), (5, 10, 0.23659, 0.76341), (10, 10, 0.72247, 1.0),
                                       (30, 1000, 0.02107, 0.04254)])
def test_wilson_interval_known_values(k, n, lo, hi):
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(lo, abs=1e-4) and b == pytest.approx(hi, abs=1e-4)


def _open():
    return riskplan.scenario_from_dict({
        "name": "open", "workspace": [8.0, 6.0], "robot": {"radius": 0.2}, "start": [0.6, 3.0, 0, 0, 0],
        "goal": [7.0, 3.0, 0, 0, 0], "goal_tolerance": {"position": 0.25},
        "obstacles": [{"circle": {"center": [4.0, 5.2], "radius": 0.3}, "sigma": 0.05}]})


def test_clear_path_never_collides_and_tracks_well():
    s = _open()
    p = riskplan.plan_aorrt(s, max_iterations=2000, time_limit=60.0, seed=1)
    r = monte_carlo(s, p.dense, runs=300, seed=3)
    if p.metrics["min_clearance"] > 0.5:
        assert r.collisions == 0
    assert r.rms_tracking_error_m < 0.1
    again = monte_carlo(s, p.dense, runs=300, seed=3)
    np.testing.assert_array_equal(again.per_run_collided, r.per_run_collided)
    assert again.rms_tracking_error_m == r.rms_tracking_error_m


def test_squeezing_past_uncertain_obstacles_collides_more():
    s = riskplan.load_scenario("paper")
    neutral = riskplan.plan_aorrt(s, max_iterations=3000, time_limit=60.0, risk_weight=0.0, seed=1)
    aware = riskplan.plan_aorrt(s, max_iterations=3000, time_limit=60.0, risk_weight=50.0, alpha=0.01, seed=1)
    y_at_rocks = [float(np.interp(4.0, p.dense[:, 1], p.dense[:, 2])) for p in (neutral, aware)]
    assert y_at_rocks[0] < 3.25 < 3.55 < y_at_rocks[1]  # through the uncertain gap / over the upper rock
    rn = monte_carlo(s, neutral.dense, runs=1000, seed=0)
    ra = monte_carlo(s, aware.dense, runs=1000, seed=0)
    assert neutral.metrics["joint_collision_risk"] > aware.metrics["joint_collision_risk"]
    assert rn.ci95[0] > ra.ci95[1]  # non-overlapping 95% intervals
    assert 0.0 <= ra.collision_rate <= rn.collision_rate <= 1.0


def test_reversing_is_tracked_as_stably_as_driving_forward():
    """A 20 s reverse, then a 20 s forward run, each the learned model's own rollout of a held command: the
    ground-truth plant tracks both within a few centimetres. (With v_r in Kanayama's heading term instead of
    |v_r|, the reverse run's error grows to tens of centimetres.)"""
    from riskplan.dynamics import load_model

    s, model = _open(), load_model()
    rover = model.rover_model()
    worst = {}
    for name, x0, u in [("reverse", [6.5, 2.0, 0.0, -0.15, 0.0], [-0.15, 0.05]),
                        ("forward", [1.5, 2.0, 0.0, 0.15, 0.0], [0.15, 0.05])]:
        x = np.asarray(rover.rollout(np.array(x0), np.array(u), 400, np.zeros(2)))
        dense = np.column_stack([0.05 * np.arange(len(x)), x])
        worst[name] = monte_carlo(s, dense, runs=50, seed=2).max_tracking_error_m
    assert worst["reverse"] < 0.08 and worst["forward"] < 0.08, worst


def test_bad_input():
    with pytest.raises(ValueError, match="expected dense"):
        monte_carlo(_open(), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="runs"):
        monte_carlo(_open(), np.zeros((5, 6)) + [0, 1, 3, 0, 0, 0], runs=0)


def test_vectorised_plant_equals_the_simulator():
    from riskplan.dynamics.simulator import SlipTerrain, true_acceleration
    from riskplan.dynamics.simulator import plant_acceleration
    t = SlipTerrain()
    rng = np.random.default_rng(8)
    v, w = rng.uniform(-0.5, 0.6, 500), rng.uniform(-1.2, 1.2, 500)
    u = rng.uniform([-0.3, -1.2], [0.6, 1.2], (500, 2))
    n = rng.normal(0, 0.5, (500, 2))
    a, al = plant_acceleration(t, v, w, u, n)
    for i in range(500):
        ref = true_acceleration(t, (v[i], w[i]), (u[i, 0], u[i, 1]), (n[i, 0], n[i, 1]))
        assert a[i] == pytest.approx(ref[0], abs=1e-14) and al[i] == pytest.approx(ref[1], abs=1e-14)


@pytest.mark.parametrize("name", ["training", "sand", "side-slope"])
def test_vectorised_plant_steps_as_the_simulator_on_every_terrain(name):
    """plant_step (N rovers, the Monte Carlo's and the drive's) integrates what simulate() integrates, the
    side slope's sideways creep and yaw pull included (noise off, so both see the same inputs)."""
    from dataclasses import replace

    from riskplan.dynamics.simulator import TERRAINS, plant_step, simulate
    t = replace(TERRAINS[name], noise_v=0.0, noise_omega=0.0)
    rng = np.random.default_rng(3)
    commands = np.repeat(rng.uniform([-0.2, -1.0], [0.5, 1.0], (20, 2)), 10, axis=0)  # 2 s at 100 Hz
    truth = simulate(commands, t, np.random.default_rng(0), x0=[1.0, 2.0, 0.3, 0.0, 0.0])["true_state"]
    x = np.array([[1.0, 2.0, 0.3, 0.0, 0.0]])
    sub = int(round(1.0 / (t.sample_rate * t.sim_dt)))
    for k in range(len(commands) - 1):
        for _ in range(sub):
            x = plant_step(t, x, commands[k:k + 1], np.zeros((1, 2)), 1.0 / (t.sample_rate * sub))
        np.testing.assert_allclose(x[0], truth[k + 1], atol=1e-12)
    if name == "side-slope":  # the slope pulls the rover off its commanded line
        flat = simulate(commands, replace(t, lateral_drift=0.0, yaw_bias=0.0), np.random.default_rng(0),
                        x0=[1.0, 2.0, 0.3, 0.0, 0.0])["true_state"]
        assert np.max(np.hypot(*(truth[:, :2] - flat[:, :2]).T)) > 0.05
