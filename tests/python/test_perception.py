"""Perception: obstacles recovered from generated clouds, no phantoms from
ground noise, sigma growing with range and noise, cloud -> scenario -> plan,
and bad clouds.

Documented recovery bounds, from two captures (at start and goal): every true
obstacle is found; each within 0.3 m (centre) and IoU >= 0.25 (partly
occluded polygons in clutter are the worst case); per scene the median centre
error is <= 0.12 m (walls seen end-on are biased about 0.11 m) and the median footprint IoU >= 0.7."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import riskplan
from riskplan.perception import CloudError, StereoSensor, perceive, read_cloud, simulate_cloud, write_ply
from riskplan.perception.pipeline import PerceptionOptions
from riskplan.perception.uncertainty import SigmaRule
from riskplan.scenario.model import CircleObstacle

CENTRE_TOL_M, CENTRE_MEDIAN_M = 0.3, 0.12
IOU_MIN, IOU_MEDIAN = 0.25, 0.7


def _mask(obstacle, X, Y):
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    d = riskplan.scenario_from_dict({
        "name": "one", "workspace": [100.0, 100.0], "robot": {"radius": 0.01}, "start": [99.0, 99.0, 0, 0, 0],
        "goal": [98.0, 99.0, 0, 0, 0], "goal_tolerance": {"position": 0.1}, "obstacles": [obstacle]}).sdf(pts)
    return (d + 0.01 <= 0).reshape(X.shape)


def _iou(a, b, center):
    g = np.arange(-1.2, 1.2, 0.01)
    X, Y = np.meshgrid(center[0] + g, center[1] + g)
    ma, mb = _mask(a, X, Y), _mask(b, X, Y)
    return (ma & mb).sum() / max((ma | mb).sum(), 1)


def _two_views(s):
    return np.array([[s.start[0], s.start[1], 0.6], [s.goal[0], s.goal[1], 0.6]])


@pytest.mark.parametrize("name", ["paper", "corridor", "boulders"])
def test_every_obstacle_recovered_without_phantoms(name):
    s = riskplan.load_scenario(name)
    origins = _two_views(s)
    res = perceive(simulate_cloud(s, seed=1, origins=origins), origins)
    found = list(res.obstacles)
    assert len(found) == len(s.obstacles), [o.footprint.center for o in found]
    errors, ious = [], []
    for t in s.obstacles:
        c = t.center if isinstance(t, CircleObstacle) else np.mean(t.vertices, axis=0)
        k = int(np.argmin([np.linalg.norm(o.footprint.center - c) for o in found]))
        o = found.pop(k)
        errors.append(np.linalg.norm(o.footprint.center - c))
        ious.append(_iou(t.to_dict(), o.to_dict(), c))
    assert max(errors) <= CENTRE_TOL_M and min(ious) >= IOU_MIN, (errors, ious)
    assert np.median(errors) <= CENTRE_MEDIAN_M and np.median(ious) >= IOU_MEDIAN, (errors, ious)


def test_no_phantoms_from_rough_sloped_ground():
    empty = riskplan.scenario_from_dict({
        "name": "flat", "workspace": [8.0, 6.0], "robot": {"radius": 0.2}, "start": [1, 3, 0, 0, 0],
        "goal": [7, 3, 0, 0, 0], "goal_tolerance": {"position": 0.2}, "obstacles": []})
    sensor = StereoSensor(origin=(1.0, 3.0, 0.6), ground_slope=(0.08, 0.03), ground_roughness=0.015)
    res = perceive(simulate_cloud(empty, sensor, seed=2), sensor.origin)
    assert res.obstacles == ()
    assert res.ground.normal[2] < np.cos(np.deg2rad(3.0))  # it did fit the slope (about 5 degrees)


def _single(center, sensor, seed=3):
    s = riskplan.scenario_from_dict({
        "name": "one", "workspace": [20.0, 8.0], "robot": {"radius": 0.2}, "start": [0.5, 4, 0, 0, 0],
        "goal": [19, 4, 0, 0, 0], "goal_tolerance": {"position": 0.2},
        "obstacles": [{"circle": {"center": list(center), "radius": 0.35}, "sigma": 0.1}]})
    res = perceive(simulate_cloud(s, sensor, seed=seed), sensor.origin)
    assert len(res.obstacles) == 1
    return res.obstacles[0].sigma


def test_sigma_grows_with_range_and_noise():
    sensor = StereoSensor(origin=(0.5, 4.0, 0.6), max_range=15.0)
    near, mid, far = (_single((x, 4.0), sensor) for x in (2.5, 5.0, 8.0))
    assert near < mid < far
    noisy = StereoSensor(origin=(0.5, 4.0, 0.6), max_range=15.0, depth_noise=0.012)
    assert _single((5.0, 4.0), noisy) > mid


def test_sigma_rule_is_monotone_in_each_factor():
    r = SigmaRule()
    base = dict(range_m=3.0, density=2000.0, fit_residual=0.03, coverage=0.5, size=0.4)
    s0 = r.sigma(**base)
    for key, bigger in (("range_m", 6.0), ("fit_residual", 0.08), ("size", 0.8)):
        assert r.sigma(**{**base, key: bigger}) > s0
    for key, smaller in (("density", 500.0), ("coverage", 0.2)):
        assert r.sigma(**{**base, key: smaller}) > s0


def test_scenario_sigma_adds_the_localisation_drift_over_the_distance_from_the_start():
    """to_scenario_dict adds SigmaRule.drift_per_m x (gap from the start to the footprint) in quadrature to every
    sigma, detected and unknown space alike; drift 0 writes the perception sigma; a negative drift is refused."""
    from riskplan.perception.pipeline import to_scenario_dict
    s = riskplan.load_scenario("paper")
    origins = _two_views(s)
    cloud = simulate_cloud(s, StereoSensor(azimuth_step_deg=0.5, elevation_step_deg=0.5), seed=4, origins=origins)
    written = {}
    for drift in (0.0, 0.02, 0.05):
        res = perceive(cloud, origins, PerceptionOptions(sigma_rule=SigmaRule(drift_per_m=drift)))
        written[drift] = to_scenario_dict(res, "p", s.start, s.goal)["obstacles"]
    n = len(res.obstacles)
    start = np.asarray(s.start[:2])
    for o, d0, d2, d5 in zip(res.obstacles, written[0.0], written[0.02], written[0.05]):
        assert d0["sigma"] == pytest.approx(o.sigma, abs=1e-4)
        f = o.footprint
        gap = (np.linalg.norm(f.center - start) - f.radius) if f.kind == "circle" else None
        if gap is not None:
            assert d2["sigma"] == pytest.approx(np.hypot(o.sigma, 0.02 * gap), abs=1e-4)
        assert d0["sigma"] < d2["sigma"] < d5["sigma"]  # every rock of the paper map is metres from the start
    unknown0, unknown2 = written[0.0][n:], written[0.02][n:]
    assert unknown0 and all(u["sigma"] == pytest.approx(0.05) for u in unknown0)
    assert max(u["sigma"] for u in unknown2) > 0.06
    with pytest.raises(ValueError, match="drift_per_m"):
        SigmaRule(drift_per_m=-0.01)


def test_cloud_to_scenario_to_plan(tmp_path):
    s = riskplan.load_scenario("paper")
    origins = _two_views(s)
    cloud = tmp_path / "c.ply"
    write_ply(cloud, simulate_cloud(s, StereoSensor(azimuth_step_deg=0.5, elevation_step_deg=0.5), seed=4,
                                    origins=origins))
    out = tmp_path / "perceived.yaml"
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", str(cloud), "--origin", "0.6", "3.0",
                           "0.6", "--origin", "7.4", "3.0", "0.6", "--goal", "7.4", "3.0", "--out", str(out),
                           "--figure", str(tmp_path / "p.png"), "--truth", "paper"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    perceived = riskplan.load_scenario(out)
    assert f"{len(s.obstacles)} obstacles from" in proc.stdout      # every rock detected, ...
    assert len(perceived.obstacles) > len(s.obstacles)              # ... then the unknown space after them
    assert "obstacles of kind 'unknown'" in proc.stdout
    from riskplan.planning import plan_aorrt
    plan = plan_aorrt(perceived, max_iterations=4000, time_limit=300.0, seed=1)
    assert plan.has_solution
    assert perceived.is_valid(plan.dense[:, 1:3]).all()
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_simulate_cli_ascii_and_binary_ply_read_back(tmp_path):
    for flag, name in (([], "b.ply"), (["--ascii"], "a.ply")):
        f = tmp_path / name
        proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", "simulate", "corridor", "--out",
                               str(f), "--resolution", "1.0", *flag], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        pts, dropped = read_cloud(f)
        assert pts.shape[1] == 3 and len(pts) > 2000 and dropped == 0
    assert b"format ascii" in (tmp_path / "a.ply").read_bytes()[:200]


def test_a_simulated_ply_carries_its_sensor_origins_and_perceive_reads_them(tmp_path):
    """perceive simulate writes each capture's origin into the PLY header; perceive takes them from there, so a
    cloud it wrote is perceived from where it was captured without --origin (the corridor's start is not (0, 0))."""
    from riskplan.perception.cloud_io import read_cloud_origins, write_ply

    f, out = tmp_path / "c.ply", tmp_path / "s.yaml"
    cli = [sys.executable, "-m", "riskplan.cli.main", "perceive"]
    proc = subprocess.run([*cli, "simulate", "corridor", "--out", str(f), "--resolution", "1.0", "--origin", "0.6",
                           "2.0", "0.6", "--origin", "2.0", "2.1", "0.6"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_allclose(read_cloud_origins(f), [[0.6, 2.0, 0.6], [2.0, 2.1, 0.6]])
    goal = riskplan.load_scenario("corridor").goal
    proc = subprocess.run([*cli, str(f), "--goal", str(goal[0]), str(goal[1]), "--out", str(out)], capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "sensor origin(s) from" in proc.stderr
    assert riskplan.load_scenario(out).start[:2].tolist() == [0.6, 2.0]
    plain = write_ply(tmp_path / "plain.ply", np.zeros((3, 3)))   # no origins: none read, and perceive says so
    assert read_cloud_origins(plain) is None


# -- bad clouds ------------------------------------------------------------------------------
def test_empty_cloud(tmp_path):
    f = tmp_path / "e.npy"
    np.save(f, np.zeros((0, 3)))
    with pytest.raises(CloudError, match="empty"):
        read_cloud(f)


def test_nan_points_are_dropped_and_counted(tmp_path):
    pts = simulate_cloud(riskplan.load_scenario("corridor"), StereoSensor(origin=(0.5, 2.0, 0.6)), seed=5)
    pts[::50] = np.nan
    f = tmp_path / "n.npy"
    np.save(f, pts)
    got, dropped = read_cloud(f)
    assert dropped == len(pts[::50]) and np.isfinite(got).all()
    np.save(f, np.full((10, 3), np.nan))
    with pytest.raises(CloudError, match="all 10 points are non-finite"):
        read_cloud(f)


def test_wrong_columns(tmp_path):
    f = tmp_path / "w.npy"
    np.save(f, np.zeros((100, 2)))
    with pytest.raises(CloudError, match=r"expected N x 3 points .* got shape \(100, 2\)"):
        read_cloud(f)
    x = tmp_path / "w.xyz"
    x.write_text("1 2 3 4\n5 6 7 8\n")
    with pytest.raises(CloudError, match="expected N x 3"):
        read_cloud(x)


def test_truncated_ply(tmp_path):
    f = tmp_path / "t.ply"
    write_ply(f, np.random.default_rng(0).uniform(size=(1000, 3)))
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    with pytest.raises(CloudError, match="truncated or corrupt PLY|not a valid PLY"):
        read_cloud(f)


def test_ply_without_xyz(tmp_path):
    from plyfile import PlyData, PlyElement
    a = np.zeros(5, dtype=[("u", "f4"), ("v", "f4")])
    f = tmp_path / "uv.ply"
    PlyData([PlyElement.describe(a, "vertex")]).write(str(f))
    with pytest.raises(CloudError, match="lack x, y, z"):
        read_cloud(f)


def test_cloud_without_ground_is_a_clear_error():
    wall = np.column_stack([np.full(5000, 2.0), np.random.default_rng(1).uniform(0, 4, 5000),
                            np.random.default_rng(2).uniform(0, 1, 5000)])
    with pytest.raises(CloudError, match="no ground plane"):
        perceive(wall, (0, 0, 0.6))


def test_all_ground_gives_no_obstacles_and_cli_refuses_missing_goal(tmp_path):
    g = np.random.default_rng(3)
    ground = np.column_stack([g.uniform(0, 6, 50000), g.uniform(0, 4, 50000), g.normal(0, 0.005, 50000)])
    assert perceive(ground, (0, 0, 0.6)).obstacles == ()
    f = tmp_path / "g.npy"
    np.save(f, ground)
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", str(f), "--out",
                           str(tmp_path / "s.yaml")], capture_output=True, text=True)
    assert proc.returncode == 2 and "--goal" in proc.stderr and "Traceback" not in proc.stderr


def test_ten_million_points_are_voxel_downsampled():
    g = np.random.default_rng(4)
    n = 10_000_000
    pts = np.empty((n, 3))
    pts[:, 0] = g.uniform(0, 8, n)
    pts[:, 1] = g.uniform(0, 6, n)
    pts[:, 2] = g.normal(0, 0.005, n)
    box = (pts[:, 0] > 3) & (pts[:, 0] < 3.5) & (pts[:, 1] > 2) & (pts[:, 1] < 2.5)
    pts[box, 2] = g.uniform(0.1, 0.5, int(box.sum()))
    res = perceive(pts, (0, 0, 0.6), PerceptionOptions())
    assert res.voxel_m > 0 and res.n_used <= PerceptionOptions().max_points and res.n_input == n
    assert len(res.obstacles) == 1
    assert np.linalg.norm(res.obstacles[0].footprint.center - [3.25, 2.25]) < 0.1


# -- what perception writes, its own loader accepts -----------------------------------------------------------
def test_the_reported_footprint_that_rounding_left_concave_is_written_convex():
    """The footprint of a new user's cloud (issue #40): after rounding to 0.1 mm the turn at (7.3476, 4.1595) was
    -4.8e-7, and the loader refused the map perception wrote."""
    from riskplan import _core
    from riskplan.perception.pipeline import _rounded

    v = [[7.406, 4.0475], [7.8989, 4.1234], [7.8644, 4.2809], [7.7295, 4.4181], [7.4935, 4.4967],
         [7.3472, 4.4034], [7.3476, 4.1595], [7.3767, 4.1037]]
    assert "non-convex" in _core.convex_polygon_problem(v)
    out = _rounded({"polygon": v, "sigma": 0.05123456})["polygon"]
    assert _core.convex_polygon_problem(out) == ""
    assert all(p in v for p in out) and len(out) == 7          # the concave vertex dropped, the rest kept


def test_every_footprint_perception_writes_loads(tmp_path):
    """A property over many clouds: clusters of points around random centres far from the origin (where 0.1 mm
    rounding is coarse against the coordinates), some with nearly collinear boundary runs; each fitted
    footprint, written as the file format writes it, is accepted by the scenario loader."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from riskplan import _core
    from riskplan.perception.footprints import fit_footprint
    from riskplan.perception.pipeline import PerceivedObstacle

    @settings(max_examples=300, deadline=None, derandomize=True)
    @given(st.integers(0, 2 ** 32 - 1))
    def check(seed):
        rng = np.random.default_rng(seed)
        centre = rng.uniform(2.0, 40.0, 2)
        n = int(rng.integers(8, 80))
        pts = centre + rng.normal(0.0, rng.uniform(0.02, 0.4), (n, 2))
        if rng.uniform() < 0.5:   # a nearly straight edge: points a few micrometres off a line
            a, b = pts[0], pts[1]
            t = rng.uniform(0, 1, 6)[:, None]
            pts = np.vstack([pts, a + t * (b - a) + rng.normal(0.0, 3e-6, (6, 2))])
        f = fit_footprint(np.column_stack([pts, np.full(len(pts), 0.3)]), circle_tol=0.0, max_vertices=12,
                          min_edge=1e-4)
        if f is None or f.kind != "polygon":
            return
        doc = PerceivedObstacle(f, 0.05, 3.0, 1.0, 1.0).to_dict()
        assert _core.convex_polygon_problem(doc["polygon"]) == "", (seed, doc["polygon"])

    check()
