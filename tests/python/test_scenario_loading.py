"""Scenario loading: bundled files load; every kind of bad input gets one
clear message naming the file, the key and the problem."""

from __future__ import annotations

import ctypes
import os
import subprocess
import sys

import numpy as np
import pytest

import riskplan
from riskplan import ScenarioError


def test_bundled_scenarios_load_and_are_immutable(bundled):
    assert bundled.name
    assert bundled.start.shape == (5,) and bundled.goal.shape == (5,)
    with pytest.raises(ValueError):
        bundled.start[0] = 1.0  # read-only arrays
    with pytest.raises(AttributeError):
        bundled.name = "x"  # frozen


def test_at_least_three_bundled_including_paper():
    names = riskplan.bundled_scenarios()
    assert len(names) >= 3 and "paper" in names


def test_round_trip_through_dict(bundled):
    again = riskplan.scenario_from_dict(bundled.to_dict())
    assert again.name == bundled.name
    np.testing.assert_array_equal(again.start, bundled.start)
    pts = np.random.default_rng(0).uniform(0, 1, (50, 2)) * bundled.workspace
    np.testing.assert_allclose(again.risk_map(pts), bundled.risk_map(pts), atol=0)


def test_polygon_order_is_normalised(paper_dict):
    paper_dict["obstacles"][2]["polygon"] = paper_dict["obstacles"][2]["polygon"][::-1]
    s = riskplan.scenario_from_dict(paper_dict)
    v = s.obstacles[2].vertices
    area2 = np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area2 > 0


def _set(d, path, value):
    keys = path.split("/")
    for k in keys[:-1]:
        d = d[int(k)] if k.isdigit() else d[k]
    last = keys[-1]
    if value is _DELETE:
        del d[last]
    elif last.isdigit():
        d[int(last)] = value
    else:
        d[last] = value


_DELETE = object()

# (mutation path, new value, expected key in message, expected problem text)
BAD_CASES = [
    ("goal", _DELETE, "goal", "missing required key"),
    ("colour", "red", "colour", "unknown key"),
    ("robot/wheels", 4, "robot.wheels", "unknown key"),
    ("obstacles/0/height", 1.0, "obstacles[0].height", "unknown key"),
    ("start", [0.6, 3.0, 0.0], "start", "expected 5 numbers, got 3"),
    ("workspace", [8.0], "workspace", "expected 2 numbers, got 1"),
    ("obstacles/0/circle/center", [4.0, 3.65, 1.0], "obstacles[0].circle.center", "expected 2 numbers"),
    ("goal/1", float("nan"), "goal[1]", "must be finite"),
    ("obstacles/1/sigma", float("inf"), "obstacles[1].sigma", "must be finite"),
    ("robot/radius", 0.0, "robot.radius", "must be > 0"),
    ("obstacles/0/circle/radius", -0.3, "obstacles[0].circle.radius", "must be > 0"),
    ("obstacles/2/sigma", 0.0, "obstacles[2].sigma", "must be > 0"),
    ("start/0", "left", "start[0]", "expected a number"),
    ("obstacles/2/polygon", [[0, 0], [2, 0], [1, 0.5], [2, 2], [0, 2]], "obstacles[2].polygon", "non-convex"),
    ("obstacles/2/polygon", [[1, 1], [2, 1], [3, 1], [2, 2]], "obstacles[2].polygon", "collinear"),
    ("obstacles/2/polygon", [[1, 1], [2, 1], [2, 1], [1, 2]], "obstacles[2].polygon", "repeat"),
    ("obstacles/2/polygon", [[1, 1], [2, 2], [2, 1], [1, 2]], "obstacles[2].polygon", "self-intersecting"),
    ("obstacles/2/polygon", [[1, 1], [2, 1]], "obstacles[2].polygon", "at least 3 vertices"),
    ("obstacles/3/polygon/1", [5.0], "obstacles[3].polygon[1]", "expected 2 numbers"),
    ("start", [-0.5, 3.0, 0.0, 0.0, 0.0], "start", "outside the workspace"),
    ("goal", [7.9, 3.0, 0.0, 0.0, 0.0], "goal", "outside the workspace"),
    ("goal", [4.0, 3.7, 0.0, 0.0, 0.0], "goal", "in collision with obstacles[0]"),
    ("start", [2.4, 1.45, 0.0, 0.0, 0.0], "start", "in collision with obstacles[5]"),
    ("goal_tolerance/position", -1.0, "goal_tolerance.position", "must be > 0"),
    ("obstacles/1", {"sigma": 0.3}, "obstacles[1]", "exactly one of 'circle' or 'polygon'"),
    ("obstacles", {"a": 1}, "obstacles", "expected a list"),
    ("robot", 0.2, "robot", "expected a mapping"),
]


@pytest.mark.parametrize("path,value,key,problem", BAD_CASES, ids=[f"{c[0]}:{c[3]}" for c in BAD_CASES])
def test_bad_scenarios_name_file_key_and_problem(paper_dict, write_yaml, path, value, key, problem):
    _set(paper_dict, path, value)
    f = write_yaml(paper_dict, "bad.yaml")
    with pytest.raises(ScenarioError) as info:
        riskplan.load_scenario(f)
    msg = str(info.value)
    assert msg.startswith(f"{f}: {key}: "), msg
    assert problem in msg, msg


def test_yaml_syntax_error_names_line(write_yaml):
    f = write_yaml("name: x\nworkspace: [6.0, 4.0\nrobot: {radius: 0.2}\n", "broken.yaml")
    with pytest.raises(ScenarioError) as info:
        riskplan.load_scenario(f)
    assert str(info.value).startswith(f"{f}: YAML syntax error: line ")


def test_top_level_must_be_mapping(write_yaml):
    f = write_yaml("- 1\n- 2\n", "list.yaml")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        riskplan.load_scenario(f)


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        riskplan.load_scenario(tmp_path / "nope.yaml")


def test_cli_reports_bad_file_without_traceback(paper_dict, write_yaml):
    paper_dict["obstacles"][0]["sigma"] = -1
    f = write_yaml(paper_dict, "bad.yaml")
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "check", str(f)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"error: {f}: obstacles[0].sigma: must be > 0, got -1"


def test_cli_check_and_show(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "check", "paper"], capture_output=True, text=True)
    assert proc.returncode == 0 and "ok" in proc.stdout
    out = tmp_path / "figs" / "risk.png"
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "show", "corridor", "--out", str(out),
                           "--resolution", "0.05"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _without_root_file_powers():
    """preexec_fn: drop CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH from the bounding set, so that a child run as
    root (the documented way to run the set-up) obeys file permissions like any user."""
    if os.geteuid() != 0:
        return
    libc = ctypes.CDLL(None, use_errno=True)
    PR_CAPBSET_DROP, CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH = 24, 1, 2
    for cap in (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH):
        if libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


def test_cli_show_to_unwritable_folder_is_clear(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "show", "paper", "--out",
                               str(ro / "x.png")], capture_output=True, text=True, preexec_fn=_without_root_file_powers)
        assert proc.returncode == 2, proc.stderr
        assert "not writable" in proc.stderr and "Traceback" not in proc.stderr
        assert not (ro / "x.png").exists()
    finally:
        ro.chmod(0o700)


def test_cli_show_into_a_file_path_is_clear(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    proc = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "show", "paper", "--out",
                           str(blocker / "x.png")], capture_output=True, text=True)
    assert proc.returncode == 2 and "cannot create folder" in proc.stderr and "Traceback" not in proc.stderr


def test_obstacle_kind_is_data_round_trips_and_is_validated(paper_dict):
    """kind (rock, the default, or unknown) is a key of the file format: absent means rock and is not written back,
    a given kind survives the round trip, anything else is refused naming the key."""
    d = dict(paper_dict, obstacles=[dict(o) for o in paper_dict["obstacles"]])
    d["obstacles"][1]["kind"] = "unknown"
    s = riskplan.scenario_from_dict(d)
    assert s.kinds == ("rock", "unknown") + ("rock",) * (len(d["obstacles"]) - 2)
    assert list(s.of_kind("unknown")) == [1]
    back = s.to_dict()
    assert "kind" not in back["obstacles"][0] and back["obstacles"][1]["kind"] == "unknown"
    assert riskplan.scenario_from_dict(back).kinds == s.kinds
    d["obstacles"][0]["kind"] = "lava"
    with pytest.raises(riskplan.ScenarioError, match=r"obstacles\[0\]\.kind: expected one of rock, unknown, got 'lava'"):
        riskplan.scenario_from_dict(d)
    d["obstacles"][0]["kind"] = ["rock"]
    with pytest.raises(riskplan.ScenarioError, match=r"obstacles\[0\]\.kind: expected one of"):
        riskplan.scenario_from_dict(d)
