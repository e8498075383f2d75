"""Unknown space in perceived maps (riskplan.perception.visibility): a rock
hidden behind a wall is inside an unknown-space obstacle of the perceived
scenario and free without it; on cluttered generated maps every true rock
lies inside the perceived map; what one capture cannot see another can; the
polygons are convex, cover every unknown cell, keep clear of start and goal,
and stay within their budget."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import yaml
import pytest
from scipy import ndimage

import riskplan
from riskplan.perception import PerceptionOptions, StereoSensor, UnknownSpaceOptions, perceive, simulate_cloud
from riskplan.perception.pipeline import to_scenario_dict
from riskplan.perception.visibility import Visibility, _cover_simplify, unknown_regions
from riskplan.scenario.generate import generate_scenario
from riskplan.scenario.outline import obstacle_outline

HIDDEN = (6.0, 3.0)   # the rock behind the wall (m)


def _wall_and_hidden_rock():
    return riskplan.scenario_from_dict({
        "name": "hidden", "workspace": [9.0, 6.0], "robot": {"radius": 0.2}, "start": [1.0, 3.0, 0, 0, 0],
        "goal": [8.5, 1.0, 0, 0, 0], "goal_tolerance": {"position": 0.25},
        "obstacles": [{"polygon": [[3.0, 2.2], [3.4, 2.2], [3.4, 3.8], [3.0, 3.8]], "sigma": 0.02},
                      {"circle": {"center": list(HIDDEN), "radius": 0.3}, "sigma": 0.05}]})


def _perceived(truth, origins, enabled=True, **unknown):
    origins = np.atleast_2d(origins)
    sensor = StereoSensor(azimuth_step_deg=0.5, elevation_step_deg=0.5, obstacle_height=1.0)  # taller than the sensor
    res = perceive(simulate_cloud(truth, sensor, seed=2, origins=origins), origins,
                   PerceptionOptions(unknown=UnknownSpaceOptions(enabled=enabled, **unknown)))
    doc = to_scenario_dict(res, "p", truth.start, truth.goal, truth.robot_radius, list(truth.workspace),
                           truth.goal_tolerance_position)
    return res, riskplan.scenario_from_dict(doc, source="perceived")


def _inside(poly, p):
    v = np.asarray(poly)
    e = np.roll(v, -1, axis=0) - v
    return bool(np.all(e[:, 0] * (p[1] - v[:, 1]) - e[:, 1] * (p[0] - v[:, 0]) >= -1e-9))


def test_a_rock_hidden_behind_a_wall_is_unknown_space_not_free_space():
    truth = _wall_and_hidden_rock()
    res, seen = _perceived(truth, [1.0, 3.0, 0.6])
    assert len(res.obstacles) == 1                       # only the wall was seen
    rock = np.array(HIDDEN) + 0.3 * np.stack([np.cos(np.linspace(0, 2 * np.pi, 24)),
                                              np.sin(np.linspace(0, 2 * np.pi, 24))], axis=1)
    assert (seen.sdf(np.vstack([rock, HIDDEN])) < 0).all()   # the whole rock lies in unknown-space obstacles
    # in front of the wall, where the sensor looked, stays free
    assert (seen.sdf(np.array([[2.0, 3.0], [2.0, 2.0], [2.5, 4.5], [5.0, 1.0]])) > 0).all()
    _, without = _perceived(truth, [1.0, 3.0, 0.6], enabled=False)
    assert len(without.obstacles) == 1 and without.sdf(np.array([HIDDEN]))[0] > 0


def test_a_second_capture_sees_into_the_first_ones_shadow():
    truth = _wall_and_hidden_rock()
    one, seen_one = _perceived(truth, [1.0, 3.0, 0.6])
    two, seen_two = _perceived(truth, [[1.0, 3.0, 0.6], [8.0, 3.0, 0.6]])
    assert min(np.linalg.norm(o.footprint.center - HIDDEN) for o in two.obstacles) < 0.1   # the rock is now seen
    # in the wall's shadow from the start, but seen from the goal, outside the rock's shadow
    gap = np.array([[4.5, 2.0], [4.5, 4.0]])
    assert (seen_one.sdf(gap) < 0).all() and (seen_two.sdf(gap) > 0).all()
    area = [sum(u.unknown_m2 for u in r.unknown_regions(truth.workspace, truth.start, truth.goal, 0.2))
            for r in (one, two)]
    assert area[1] < 0.5 * area[0]


@pytest.mark.parametrize("seed", [7, 33])
def test_every_true_rock_of_a_cluttered_map_lies_inside_the_perceived_map(seed):
    # what two captures miss (rocks in shadows, corners a fitted circle cuts short) is unknown space
    truth = riskplan.scenario_from_dict(generate_scenario(seed), source=f"generated-{seed}")
    origins = np.array([[truth.start[0], truth.start[1], 0.6], [truth.goal[0], truth.goal[1], 0.6]])
    clouds = [simulate_cloud(truth, seed=3 + i, origins=o[None]) for i, o in enumerate(origins)]
    cloud = np.concatenate(clouds)
    capture = np.concatenate([np.full(len(c), i) for i, c in enumerate(clouds)])
    beyond = {}
    for enabled, known in ((True, False), (True, True), (False, False)):   # known: each point's capture is given
        res = perceive(cloud, origins, PerceptionOptions(unknown=UnknownSpaceOptions(enabled=enabled)),
                       capture=capture if known else None)
        seen = riskplan.scenario_from_dict(to_scenario_dict(res, "p", truth.start, truth.goal, truth.robot_radius,
                                                            list(truth.workspace), truth.goal_tolerance_position))
        beyond[enabled, known] = max(float(np.max(seen.sdf(obstacle_outline(ob, 0.0, 100)) + seen.robot_radius))
                                     for ob in truth.obstacles)   # how far a true boundary point lies outside
        assert len(res.obstacles) < len(truth.obstacles)   # some rocks were never seen
    assert beyond[True, False] <= 0.02 and beyond[True, True] <= 0.02 and beyond[False, False] > 0.1, beyond


def test_a_return_marks_free_only_the_ray_of_the_capture_that_saw_it():
    # A looks north and never sees the rock east of it; B, north-east of the rock, looks south-west past it.
    # The line from A to some of B's ground returns crosses the rock: counted for A, they marked the rock free
    # (no detected footprint to cut the line), and a committed prefix could be planned into it
    from riskplan.driving.options import CameraOptions
    from riskplan.driving.sensing import capture
    truth = riskplan.scenario_from_dict({
        "name": "behind", "workspace": [8.0, 6.0], "robot": {"radius": 0.2}, "start": [1.0, 1.0, 0, 0, 0],
        "goal": [7.0, 5.0, 0, 0, 0], "goal_tolerance": {"position": 0.25},
        "obstacles": [{"circle": {"center": [3.0, 1.0], "radius": 0.3}, "sigma": 0.02}]})
    camera = CameraOptions()
    shots = [capture(truth, np.array([1.0, 1.0, np.pi / 2, 0, 0]), np.array([1.0, 1.0, np.pi / 2, 0, 0]), camera, 1),
             capture(truth, np.array([4.5, 3.0, -2.6, 0, 0]), np.array([4.5, 3.0, -2.6, 0, 0]), camera, 2)]
    cloud = np.concatenate([c.points for c in shots])
    origins = np.array([c.origin for c in shots])
    ids = np.concatenate([np.full(len(c.points), i) for i, c in enumerate(shots)])
    rock_far_side = np.array([[2.75, 0.85], [3.0, 0.72], [2.8, 1.0]])   # hidden from B by the rock itself
    for known, free in ((True, False), (False, True)):
        res = perceive(cloud, origins, capture=ids if known else None)
        mask = res.visibility.seen_mask(truth.workspace, 0.1)
        cells = np.floor(rock_far_side / 0.1).astype(int)
        assert mask[cells[:, 0], cells[:, 1]].any() == free, known
        if known:   # the rock's hidden side lies in unknown space of the perceived map
            doc = to_scenario_dict(res, "p", truth.start, truth.goal, 0.2, list(truth.workspace))
            assert (riskplan.scenario_from_dict(doc).sdf(rock_far_side) + 0.2 < 0).all()


def _crossed(hit_noise, near_range=3.0):
    """A return at (5.05, 0.05) m with depth sigma hit_noise (m), and a seen ray from (5.05, 1.55) m straight down
    through its cell for near_range (m), its end's sigma 0.004 near_range^2: is the return's cell seen?"""
    bearings = np.full((2, 2), np.nan)
    bearings[0, 0], bearings[1, 0] = 0.0, -np.pi / 2
    ranges = np.array([[4.5, 0.0], [near_range, 0.0]])
    vis = Visibility(np.array([[0.0, 0.0], [5.05, 1.55]]), bearings, ranges, hits=np.array([[5.05, 0.05]]),
                     hit_noise=None if hit_noise is None else np.array([hit_noise]), depth_noise_per_m2=0.004)
    return bool(vis.seen_mask((8.0, 3.0), 0.1)[50, 0])


def test_a_far_captures_noisy_return_is_overruled_by_a_precise_ray_through_its_cell():
    assert _crossed(0.1)              # 0.1 m (a capture 5 m away) against 0.036 m: the precise ray wins
    assert not _crossed(None)         # the return's capture is not known: occupied wins
    assert not _crossed(0.05)         # not twice as precise as the return: occupied wins
    assert not _crossed(0.1, 1.56)    # the ray ends 1 cm past the cell: within its noise and a cell, it shows nothing
    # a single capture implies its points' capture; its rays never overrule its own returns
    truth = _wall_and_hidden_rock()
    o = np.array([[1.0, 3.0, 0.6]])
    cloud = simulate_cloud(truth, seed=2, origins=o)
    res = perceive(cloud, o)
    assert res.visibility.hit_noise is not None
    from dataclasses import replace
    np.testing.assert_array_equal(res.visibility.seen_mask(truth.workspace, 0.1),
                                  replace(res.visibility, hit_noise=None).seen_mask(truth.workspace, 0.1))


def test_perceive_refuses_bad_capture_indices():
    o = np.array([[1.0, 3.0, 0.6], [8.0, 3.0, 0.6]])
    cloud = simulate_cloud(_wall_and_hidden_rock(), seed=2, origins=o)
    for bad in (np.zeros(len(cloud) - 1, dtype=int), np.full(len(cloud), 2), np.zeros(len(cloud))):
        with pytest.raises(riskplan.RiskplanError, match="capture"):
            perceive(cloud, o, capture=bad)
    # the capture indices follow the points a voxel grid keeps
    half = len(cloud) // 2
    capture = (np.arange(len(cloud)) >= half).astype(int)
    res = perceive(cloud, o, PerceptionOptions(max_points=half // 2), capture=capture)
    vis = res.visibility
    assert res.voxel_m > 0 and len(vis.hit_noise) == len(vis.hits) > 0 and np.all(np.isfinite(vis.hit_noise))


def test_polygons_are_convex_cover_every_unknown_cell_and_keep_clear_of_start_and_goal():
    truth = riskplan.load_scenario("boulders")
    origins = np.array([[truth.start[0], truth.start[1], 0.6], [truth.goal[0], truth.goal[1], 0.6]])
    res, seen = _perceived(truth, origins)               # the loader checks each polygon is convex
    regions = res.unknown_regions(truth.workspace, truth.start, truth.goal, truth.robot_radius)
    opts = res.unknown_options
    assert 0 < len(regions) <= opts.max_regions
    assert all(len(u.vertices) <= opts.max_vertices for u in regions)
    # every unknown cell in a group large enough to count, away from start and goal, lies inside some polygon
    cell = opts.cell_m
    unknown = ~res.visibility.seen_mask(truth.workspace, cell)
    labels, n = ndimage.label(unknown)
    sizes = ndimage.sum(unknown, labels, range(1, n + 1))
    counted = np.isin(labels, 1 + np.flatnonzero(sizes * cell * cell >= opts.min_region_m2 + 0.5 * cell * cell))
    centres = (np.argwhere(counted) + 0.5) * cell
    clear = truth.robot_radius + opts.keep_clear_m + cell
    far = centres[(np.linalg.norm(centres - truth.start[:2], axis=1) > clear)
                  & (np.linalg.norm(centres - truth.goal[:2], axis=1) > clear)]
    assert len(far) > 100
    assert all(any(_inside(u.vertices, p) for u in regions) for p in far)
    assert sum(u.unknown_m2 for u in regions) <= unknown.sum() * cell * cell + 1e-9
    # the rover disc at start and goal touches none of them
    n = len(res.obstacles)
    for p in (truth.start, truth.goal):
        d = seen.sdf(np.asarray(p)[None, :2], per_obstacle=True)[0][n:]
        assert d.min() >= opts.keep_clear_m - 1e-6


def test_vertex_reduction_only_grows_the_polygon():
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    circle = np.stack([np.cos(t), np.sin(t)], axis=1)
    small = _cover_simplify(circle, 6)
    assert len(small) == 6
    assert all(_inside(small, p) for p in circle)
    area = 0.5 * np.sum(small[:, 0] * np.roll(small[:, 1], -1) - np.roll(small[:, 0], -1) * small[:, 1])
    assert np.pi < area < 1.2 * np.pi


def test_a_ragged_unknown_edge_is_held_to_the_polygon_budget():
    # one origin sees a ragged disc of radius 3.7-4.3 m; the rest of a 12 x 12 m map is unknown
    bearings = (np.arange(720) + 0.5) / 720 * 2 * np.pi - np.pi
    vis = Visibility(np.array([[6.0, 6.0]]), bearings[None], 4.0 + 0.3 * np.sin(np.arange(720) * 0.7)[None])
    keep = [(np.array([6.0, 6.0]), 0.4), (np.array([7.0, 6.0]), 0.4)]
    free = unknown_regions(vis, (12.0, 12.0), keep, UnknownSpaceOptions(max_regions=10_000))
    held = unknown_regions(vis, (12.0, 12.0), keep, UnknownSpaceOptions(max_regions=20))
    assert len(held) <= 20 < len(free)
    assert sum(u.unknown_m2 for u in held) == pytest.approx(sum(u.unknown_m2 for u in free))
    assert not any(_inside(u.vertices, p) for u in held for p in ((6.0, 6.0), (7.0, 6.0), (8.0, 8.0)))
    assert all(any(_inside(u.vertices, p) for u in held) for p in ((0.5, 0.5), (11.5, 6.0), (6.0, 11.5)))


@pytest.mark.parametrize("bad, match", [(dict(cell_m=0.0), "cell_m"),
                                        (dict(max_overreach_m=0.6, overreach_limit_m=0.5), "overreach_limit_m"),
                                        (dict(max_regions=0), "max_regions"), (dict(bearing_bins=4), "bearing_bins")])
def test_bad_options_name_the_field(bad, match):
    with pytest.raises(ValueError, match=match):
        UnknownSpaceOptions(**bad)


def _wall_cloud(tmp_path):
    """The wall-and-hidden-rock map captured once from (1, 3), saved as a .npy cloud."""
    cloud = tmp_path / "c.npy"
    np.save(cloud, simulate_cloud(_wall_and_hidden_rock(), StereoSensor(origin=(1.0, 3.0, 0.6), azimuth_step_deg=0.5,
                                                                        elevation_step_deg=0.5, obstacle_height=1.0),
                                  seed=2))
    return cloud


def test_cli_reports_unknown_space_and_can_leave_it_out(tmp_path):
    cloud = _wall_cloud(tmp_path)
    counts = {}
    for flag in ([], ["--no-unknown"]):
        out = tmp_path / f"s{len(flag)}.yaml"
        proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", str(cloud), "--origin", "1",
                               "3", "0.6", "--goal", "8.5", "1", "--out", str(out), *flag], capture_output=True,
                              text=True)
        assert proc.returncode == 0, proc.stderr
        counts[bool(flag)] = (len(riskplan.load_scenario(out).obstacles), proc.stdout)
    assert counts[True][0] == 1 and "unknown space" not in counts[True][1]
    scenario = riskplan.load_scenario(tmp_path / "s0.yaml")
    n_unknown = len(scenario.of_kind("unknown"))
    assert counts[False][0] == 1 + n_unknown and n_unknown > 0  # the kinds are in the file, not in prose
    assert scenario.kinds == ("rock",) + ("unknown",) * n_unknown
    assert f"unknown space: {n_unknown} obstacles of kind 'unknown'" in counts[False][1]
    # ... and says where to look next: past the wall, through seen space, most of the way to the goal
    view = re.search(r"next best view: capture from \(([-\d.]+), ([-\d.]+)\) m", counts[False][1])
    assert view, counts[False][1]
    x, y = float(view[1]), float(view[2])
    assert x > 3.4 and np.hypot(x - 8.5, y - 1.0) < 0.5 * np.hypot(1.0 - 8.5, 3.0 - 1.0), (x, y)
    assert riskplan.load_scenario(tmp_path / "s0.yaml").sdf(np.array([[x, y]]))[0] >= 0.05
    # the goal lies in the wall's shadow: no seen route, and the planner says why
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "plan", str(tmp_path / "s0.yaml"), "--out",
                           str(tmp_path / "plan"), "--refiner", "none", "--max-iterations", "300", "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "polygons of space the sensor did not see" in proc.stdout and "Traceback" not in proc.stderr
    bare = scenario.to_dict()  # the note comes from the obstacles' kind, not from the description's prose
    del bare["description"]
    (tmp_path / "bare.yaml").write_text(yaml.safe_dump(bare))
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "plan", str(tmp_path / "bare.yaml"), "--out",
                           str(tmp_path / "plan"), "--refiner", "none", "--max-iterations", "300", "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 3 and f"note: {n_unknown} obstacles are polygons of space" in proc.stdout
    small = tmp_path / "small.yaml"   # a smaller workspace holds less unknown space
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", str(cloud), "--origin", "1", "3",
                           "0.6", "--goal", "2.5", "3", "--workspace", "4", "6", "--out", str(small)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert list(riskplan.load_scenario(small).workspace) == [4.0, 6.0]
    assert "route: the seen space holds one to the goal" in proc.stdout and "next best view" not in proc.stdout
    assert len(riskplan.load_scenario(small).obstacles) < counts[False][0]
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", str(cloud), "--origin", "1", "3",
                           "0.6", "--goal", "2.5", "3", "--workspace", "4", "-1", "--out", str(small)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "--workspace" in proc.stderr and "Traceback" not in proc.stderr


def test_cli_drift_per_m_sets_the_localisation_term_and_refuses_a_negative_one(tmp_path):
    cloud = _wall_cloud(tmp_path)
    sigmas = {}
    for drift in ("0", "0.05"):
        out = tmp_path / f"d{drift}.yaml"
        proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", str(cloud), "--origin", "1",
                               "3", "0.6", "--goal", "8.5", "1", "--drift-per-m", drift, "--out", str(out)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        assert f"with {float(drift):g} x the distance from the start" in proc.stdout
        sigmas[drift] = [o.sigma for o in riskplan.load_scenario(out).obstacles]
    assert len(sigmas["0"]) == len(sigmas["0.05"])
    assert all(b > a for a, b in zip(sigmas["0"], sigmas["0.05"]))  # the wall is 2 m from the start
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "perceive", str(cloud), "--origin", "1", "3",
                           "0.6", "--goal", "8.5", "1", "--drift-per-m", "-0.1", "--out", str(tmp_path / "x.yaml")],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "--drift-per-m" in proc.stderr and "Traceback" not in proc.stderr
