"""The uncertain obstacle space: C++ and JAX agree to 1e-9; the analytic
distances agree with FCL; kappa agrees with scipy; RiskMap has the paper's
properties."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

import riskplan
from riskplan import _core
from riskplan.risk import fields_jax as fj


def _points(scenario, n, seed):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.5, 1.0, (n, 2)) * (scenario.workspace + 0.5)
    # also points near and inside every obstacle
    near = []
    for o in scenario.obstacles:
        c = o.center if hasattr(o, "center") else np.mean(o.vertices, axis=0)
        near.append(c + rng.normal(0, 0.5, (n // 10, 2)))
    return np.concatenate([pts] + near)


def test_cpp_and_jax_fields_agree(bundled):
    pts = _points(bundled, 3000, 1)
    obs = fj.JaxObstacles.from_scenario(bundled)
    d_cpp = bundled.sdf(pts, per_obstacle=True)
    d_jax = np.asarray(fj.batched(fj.clearances, obs)(pts))
    assert (d_cpp < 0).any() and (d_cpp > 0).any()  # inside and outside both sampled
    np.testing.assert_allclose(d_jax, d_cpp, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(fj.batched(fj.risk_map, obs)(pts)), bundled.risk_map(pts), atol=1e-9)
    for alpha in (0.05, 0.2, 0.7):
        np.testing.assert_allclose(np.asarray(fj.batched(fj.risk_sdf, obs)(pts, alpha)),
                                   bundled.risk_sdf(pts, alpha), atol=1e-9)
    knots = pts[:40]
    assert abs(float(fj.trajectory_risk(obs, knots)) - riskplan.trajectory_risk(bundled, knots)) < 1e-9


def test_jax_gradient_matches_finite_differences(bundled):
    import jax

    obs = fj.JaxObstacles.from_scenario(bundled)
    g = jax.jit(jax.grad(lambda p: fj.risk_map(obs, p)))
    rng = np.random.default_rng(2)
    pts = _points(bundled, 200, 3)
    h = 1e-6
    for p in pts[rng.choice(len(pts), 60, replace=False)]:
        fd = [(bundled.risk_map([p + h * e])[0] - bundled.risk_map([p - h * e])[0]) / (2 * h) for e in np.eye(2)]
        np.testing.assert_allclose(np.asarray(g(p)), fd, atol=1e-5)


@pytest.mark.parametrize("alpha", [1e-4, 0.01, 0.05, 0.1, 0.25, 0.5, 0.9, 0.999])
def test_kappa_matches_scipy(alpha):
    expected = norm.pdf(norm.ppf(1 - alpha)) / alpha
    assert riskplan.cvar_kappa(alpha) == pytest.approx(expected, rel=1e-12)
    assert float(fj.cvar_kappa(alpha)) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.1, 1.5])
def test_kappa_rejects_bad_alpha(alpha):
    with pytest.raises(ValueError, match="alpha"):
        riskplan.cvar_kappa(alpha)


def test_analytic_distance_matches_fcl_on_separated_poses(bundled):
    rng = np.random.default_rng(4)
    pts = rng.uniform(0.2, 1.0, (400, 2)) * (bundled.workspace - 0.2)
    d = bundled.sdf(pts, per_obstacle=True)
    checked = 0
    for p, row in zip(pts, d):
        for i, di in enumerate(row):
            if di > 0.05:
                assert bundled.checker.fcl_distance(i, p) == pytest.approx(di, abs=1e-4)
                checked += 1
    assert checked > 100


def test_fcl_collision_agrees_with_clearance(bundled):
    pts = _points(bundled, 2000, 5)
    d = bundled.sdf(pts)
    hit = bundled.in_collision(pts)
    clear = np.abs(d) > 1e-6
    np.testing.assert_array_equal(hit[clear], d[clear] < 0)
    assert hit.any()


def test_riskmap_bounds_and_saturation(bundled):
    pts = _points(bundled, 2000, 6)
    r = bundled.risk_map(pts)
    assert np.all((r >= 0) & (r <= 1))
    # the disc tangent to an obstacle has r_i = 1, so RiskMap saturates at 1
    o = bundled.obstacles[0]
    if hasattr(o, "center"):
        p = o.center + np.array([o.radius + bundled.robot_radius, 0.0])
    else:
        v = o.vertices
        e = v[1] - v[0]
        n = np.array([e[1], -e[0]]) / np.linalg.norm(e)
        p = 0.5 * (v[0] + v[1]) + bundled.robot_radius * n
    assert bundled.risk_map([p])[0] == pytest.approx(1.0, abs=1e-12)


def _scenario(sigmas, centers):
    return riskplan.scenario_from_dict({
        "name": "t", "workspace": [6.0, 4.0], "robot": {"radius": 0.2},
        "start": [0.5, 0.5, 0, 0, 0], "goal": [5.5, 0.5, 0, 0, 0], "goal_tolerance": {"position": 0.2},
        "obstacles": [{"circle": {"center": list(c), "radius": 0.3}, "sigma": s} for s, c in zip(sigmas, centers)],
    })


def test_riskmap_monotone_in_each_obstacle_risk():
    # Raising sigma_i raises r_i at every point off the boundary; RiskMap must not fall.
    pts = np.random.default_rng(7).uniform(0, 1, (2000, 2)) * [6.0, 4.0]
    centers = [(2.0, 2.0), (4.0, 2.5)]
    base = _scenario([0.1, 0.2], centers).risk_map(pts)
    for which in range(2):
        sig = [0.1, 0.2]
        sig[which] *= 1.5
        bigger = _scenario(sig, centers).risk_map(pts)
        assert np.all(bigger >= base - 1e-15)
        assert np.any(bigger > base + 1e-3)


def test_riskmap_fusion_saturates_not_adds():
    pts = np.array([[3.0, 2.0]])
    one = _scenario([0.4], [(2.2, 2.0)]).risk_map(pts)[0]
    two = _scenario([0.4, 0.4], [(2.2, 2.0), (3.8, 2.0)]).risk_map(pts)[0]
    assert two == pytest.approx(1 - (1 - one) ** 2, abs=1e-14)
    assert one < two < min(1.0, 2 * one)


def test_risk_sdf_is_clearance_minus_kappa_sigma(bundled):
    pts = _points(bundled, 500, 8)
    d = bundled.sdf(pts, per_obstacle=True)
    k = riskplan.cvar_kappa(0.1)
    np.testing.assert_allclose(bundled.risk_sdf(pts, 0.1), np.min(d - k * bundled.sigmas, axis=1), atol=1e-15)


def test_trajectory_risk_excludes_start_and_accumulates(bundled):
    W, H = bundled.workspace
    line = np.stack([np.linspace(0.3, W - 0.3, 30), np.full(30, H / 2)], axis=1)
    r = bundled.risk_map(line)
    assert riskplan.trajectory_risk(bundled, line) == pytest.approx(1 - np.prod(1 - r[1:]), abs=1e-14)
    assert riskplan.trajectory_risk(bundled, line[:1]) == 0.0
    with pytest.raises(ValueError, match="expected shape"):
        riskplan.trajectory_risk(bundled, np.zeros(3))


def test_points_shape_is_checked(bundled):
    with pytest.raises(ValueError, match=r"expected shape \(N, 2\)"):
        bundled.risk_map(np.zeros((3, 1)))


def test_polygon_core_rejects_directly():
    with pytest.raises(ValueError, match="non-convex"):
        _core.ConvexPolygon([[0, 0], [2, 0], [1, 0.5], [2, 2], [0, 2]])


def _mixed_scenario(shift=0.0):
    """Circles, a triangle, a pentagon and a square: vertex counts the padding must round up."""
    pentagon = [[6.0 + shift + 0.6 * np.cos(a), 2.0 + 0.6 * np.sin(a)] for a in np.linspace(0, 2 * np.pi, 6)[:-1]]
    return riskplan.scenario_from_dict({
        "name": "mixed", "workspace": [9.0, 5.0], "robot": {"radius": 0.25},
        "start": [0.5, 0.5, 0.0, 0.0, 0.0], "goal": [8.5, 4.5, 0.0, 0.0, 0.0], "goal_tolerance": {"position": 0.3},
        "obstacles": [{"circle": {"center": [2.0 + shift, 2.5], "radius": 0.4}, "sigma": 0.1},
                      {"polygon": [[3.5, 0.5], [4.5, 0.6], [4.0, 1.5]], "sigma": 0.05},
                      {"polygon": pentagon, "sigma": 0.2},
                      {"circle": {"center": [7.5, 3.8], "radius": 0.3}, "sigma": 0.03},
                      {"polygon": [[1.0, 3.8], [1.6, 3.8], [1.6, 4.4], [1.0, 4.4]], "sigma": 0.08}],
    })


def test_padded_obstacles_change_no_field_or_gradient():
    """JaxObstacles.padded (what the SCP compiles with) adds far-away masked obstacles and repeats vertices
    to bucketed sizes: every field and its gradient stay equal (1e-12), and still equal the C++ core's."""
    import jax

    s = _mixed_scenario()
    raw = fj.JaxObstacles.from_scenario(s)
    pad = raw.padded()
    assert sorted(v.shape[1] for v, _ in raw.polygons) == [3, 4, 5]
    assert [v.shape[:2] for v, _ in pad.polygons] == [(4, 4), (4, 8)] and len(pad.circles[1]) == 8
    assert pad.count == 8 + 8 and int(pad.real.sum()) == 5
    pts = np.random.default_rng(3).uniform([-0.5, -0.5], [9.5, 5.5], size=(2000, 2))
    for fn in (fj.risk_map, fj.min_clearance, lambda o, p: fj.risk_sdf(o, p, 0.05)):
        a, b = (np.asarray(jax.jit(jax.vmap(lambda p: fn(o, p)))(pts)) for o in (raw, pad))
        ga, gb = (np.asarray(jax.jit(jax.vmap(jax.grad(lambda p: fn(o, p))))(pts)) for o in (raw, pad))
        np.testing.assert_allclose(b, a, atol=1e-12)
        np.testing.assert_allclose(gb, ga, atol=1e-12)
    np.testing.assert_allclose(np.asarray(fj.batched(fj.risk_map, pad)(pts)), s.risk_map(pts), atol=1e-9)
    d = np.asarray(fj.batched(fj.clearances, pad)(pts))
    np.testing.assert_allclose(d[:, :5], np.asarray(fj.batched(fj.clearances, raw)(pts)), atol=1e-12)
    assert np.all(d[:, 5:] > 1e5)  # the padding is far away
    with pytest.raises(ValueError, match="bucket"):
        raw.padded(circle_bucket=0)
