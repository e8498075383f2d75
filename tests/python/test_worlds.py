"""One world drawn from a scenario's uncertain obstacles (riskplan.evaluation.worlds) and Monte Carlo in it:
the world's boundaries are the belief's moved by delta_i, the draw is seeded and keeps every obstacle, and a
plan validated in a fixed world collides as that world's geometry says."""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import binomtest, norm
import pytest

import riskplan
from riskplan.evaluation import draw_displacements, monte_carlo, realized_world
from riskplan.evaluation.worlds import MIN_INRADIUS
from riskplan.scenario.outline import inradius
from riskplan.scenario.model import CircleObstacle


def _mixed():
    """A triangle, a square, a thin pentagon and two circles, sigmas up to 0.3 m so that draws shrink hard."""
    return riskplan.scenario_from_dict({
        "name": "mixed", "workspace": [8.0, 6.0], "robot": {"radius": 0.2}, "start": [0.6, 3.0, 0, 0, 0],
        "goal": [7.4, 3.0, 0, 0, 0], "goal_tolerance": {"position": 0.25},
        "obstacles": [
            {"polygon": [[2.0, 1.0], [3.0, 1.2], [2.4, 2.0]], "sigma": 0.1},
            {"polygon": [[4.0, 4.0], [4.6, 4.0], [4.6, 4.6], [4.0, 4.6]], "sigma": 0.3},
            {"polygon": [[5.0, 1.0], [6.5, 1.1], [6.6, 1.3], [5.8, 1.45], [4.9, 1.2]], "sigma": 0.2},
            {"circle": {"center": [3.0, 4.5], "radius": 0.3}, "sigma": 0.05},
            {"circle": {"center": [6.5, 4.5], "radius": 0.1}, "sigma": 0.3}]})


def _raw_sdf(scenario, points):
    """Each obstacle's own signed distance (m) at points (N, 2), without the rover radius: (N, n)."""
    return scenario.sdf(points, per_obstacle=True) + scenario.robot_radius


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_world_boundaries_are_the_beliefs_moved_by_delta(seed):
    s = _mixed()
    delta = draw_displacements(s, seed)
    w = realized_world(s, delta)
    assert len(w.obstacles) == len(s.obstacles) and np.array_equal(w.sigmas, s.sigmas)
    for i, (o, ow) in enumerate(zip(s.obstacles, w.obstacles)):
        if isinstance(o, CircleObstacle):
            assert ow.radius == pytest.approx(o.radius + delta[i], abs=1e-15)
            continue
        # every vertex of the world's polygon lies at signed distance delta_i from the belief's boundary: exactly
        # for an inset, within the circumscribed arcs' 2% for an outward offset
        d = _raw_sdf(s, ow.vertices)[:, i]
        assert np.all(d >= delta[i] - 1e-9)
        assert np.all(d <= delta[i] + 0.02 * abs(delta[i]) + 1e-9)
    # away from corners, the world's rover clearance is the belief's minus delta (what the Monte Carlo checks)
    rng = np.random.default_rng(seed)
    p = rng.uniform([0, 0], s.workspace, (20000, 2))
    cw, cb = w.sdf(p, per_obstacle=True), s.sdf(p, per_obstacle=True) - delta
    near = np.minimum(cw, cb) < 0.3
    assert np.mean((cw < 0) != (cb < 0)) < 1e-3
    assert np.median(np.abs(cw - cb)[near]) < 1e-6


def test_draw_is_seeded_follows_sigma_and_keeps_every_obstacle():
    s = _mixed()
    np.testing.assert_array_equal(draw_displacements(s, 7), draw_displacements(s, 7))
    assert not np.array_equal(draw_displacements(s, 7), draw_displacements(s, 8))
    draws = np.array([draw_displacements(s, k) for k in range(400)])
    floors = np.array([min(0.0, MIN_INRADIUS - inradius(o)) for o in s.obstacles])
    assert np.all(draws >= floors - 1e-15)
    assert np.any(np.isclose(draws[:, 4], floors[4]))   # the 0.1 m circle with sigma 0.3 m is clipped often
    # the large square (inradius 0.3 m, sigma 0.3 m) is clipped one time in six: below the floor the draws collapse
    sq = draws[:, 1]
    assert np.mean(sq == floors[1]) == pytest.approx(0.16, abs=0.05)
    assert np.std(draws[:, 3]) == pytest.approx(0.05, rel=0.15) and abs(np.mean(draws[:, 3])) < 0.01
    for k in range(0, 400, 40):   # every world keeps a core of at least MIN_INRADIUS
        w = realized_world(s, draws[k])
        assert min(inradius(o) for o in w.obstacles) >= MIN_INRADIUS - 1e-6


def test_inradius_of_known_shapes():
    s = _mixed()
    assert inradius(s.obstacles[1]) == pytest.approx(0.3, abs=1e-7)      # 0.6 m square
    assert inradius(s.obstacles[3]) == 0.3
    a, b, c = (np.asarray(v) for v in s.obstacles[0].vertices)
    area = 0.5 * abs((b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0])
    perimeter = sum(np.linalg.norm(p - q) for p, q in ((a, b), (b, c), (c, a)))
    assert inradius(s.obstacles[0]) == pytest.approx(2 * area / perimeter, abs=1e-7)   # a triangle's r = A / s


def test_realized_world_refuses_bad_displacements():
    s = _mixed()
    with pytest.raises(ValueError, match="shape"):
        realized_world(s, np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        realized_world(s, [0, 0, 0, math.nan, 0])
    with pytest.raises(ValueError, match="removes an obstacle"):
        realized_world(s, [0, -0.3, 0, 0, 0])
    with pytest.raises(ValueError, match="min_inradius"):
        draw_displacements(s, 1, min_inradius=-1.0)


def _line_past_a_rock():
    """A rock 0.2 m off a straight 0.3 m/s line (nominal clearance 0.2 m), and that line as a dense reference."""
    s = riskplan.scenario_from_dict({
        "name": "rock", "workspace": [8.0, 6.0], "robot": {"radius": 0.2}, "start": [0.6, 3.0, 0, 0, 0],
        "goal": [7.0, 3.0, 0, 0, 0], "goal_tolerance": {"position": 0.25},
        "obstacles": [{"circle": {"center": [4.0, 3.6], "radius": 0.2}, "sigma": 0.1}]})
    t = np.arange(0.0, 20.0, 0.1)
    dense = np.stack([t, 0.6 + 0.3 * t, np.full_like(t, 3.0), 0 * t, np.full_like(t, 0.3), 0 * t], axis=1)
    return s, dense


def test_monte_carlo_in_a_fixed_world():
    s, dense = _line_past_a_rock()
    grown = monte_carlo(s, dense, runs=100, seed=1, displacement=[0.3])     # the rock reaches over the line
    shrunk = monte_carlo(s, dense, runs=100, seed=1, displacement=[-0.15])  # 0.35 m clearance
    belief = monte_carlo(s, dense, runs=400, seed=1)                         # 2 sigma: Phi(-2) = 2.3%
    assert grown.collision_rate == 1.0 and shrunk.collision_rate == 0.0
    # over the belief the line collides when delta > 0.2 m = 2 sigma, P = Phi(-2), widened a little by the
    # tracking noise: the rate (measured 1.75%) is consistent with Phi(-2) at 1%
    assert belief.collisions > 0 and binomtest(belief.collisions, 400, norm.cdf(-2.0)).pvalue > 0.01
    # the fixed world's only randomness is the tracking noise: the same tracks as the belief's runs
    assert shrunk.rms_tracking_error_m == pytest.approx(
        monte_carlo(s, dense, runs=100, seed=1).rms_tracking_error_m, rel=1e-12)
    with pytest.raises(ValueError, match="displacement"):
        monte_carlo(s, dense, runs=10, displacement=[0.1, 0.2])
