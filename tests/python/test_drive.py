"""The drive loop (riskplan.drive): perceive, plan, drive and replan, on small worlds with planning budgets in
iterations. Each mission runs a few simulated seconds; the simulated clock charges plans their documented time,
so what a drive does depends on its seed alone."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import riskplan
from riskplan.drive import DriveOptions, DrivePlanning, drive
from riskplan.drive.mission import _Mission
from riskplan.drive.peers import CostmapPlanner, drive_planner
from riskplan.drive.record import drive_document, without_measured, write_drive_json
from riskplan.drive.rover import braking_path
from riskplan.dynamics import load_conformal, load_model
from riskplan.scenario.loader import scenario_from_dict

MODEL, CONFORMAL = load_model(), load_conformal()

SMALL = {
    "name": "small-drive",
    "workspace": [4.5, 3.0],
    "robot": {"radius": 0.2},
    "start": [0.5, 1.5, 0.0, 0.0, 0.0],
    "goal": [4.0, 1.5, 0.0, 0.0, 0.0],
    "goal_tolerance": {"position": 0.3},
    "obstacles": [{"circle": {"center": [2.2, 1.45], "radius": 0.3}, "sigma": 0.02}],
}
WALLED = dict(SMALL, name="walled", obstacles=[{"polygon": [[2.0, 0.0], [2.4, 0.0], [2.4, 3.0], [2.0, 3.0]],
                                               "sigma": 0.02}])
QUICK = DriveOptions(max_time_s=60.0, planning=DrivePlanning(first_iterations=3000, replan_iterations=800))


def _scenario(doc):
    return scenario_from_dict(doc, source="test")


@pytest.fixture(scope="module")
def small_drive():
    return drive(_scenario(SMALL), QUICK, seed=3, model=MODEL, conformal=CONFORMAL)


def test_a_drive_on_a_small_world_reaches_its_goal(small_drive):
    r = small_drive
    assert r.status == "reached", [c["reason"] for c in r.cycles]
    assert r.summary["collisions"] == 0
    goal = np.array(SMALL["goal"][:2])
    assert np.hypot(*(r.true_path[-1, 1:3] - goal)) < 0.3 + 3 * 0.05  # the tolerance, plus the localisation drift
    # the rover went around the rock it could not see at first, never through it
    world = _scenario(r.world)
    assert (world.sdf(r.true_path[:, 1:3]) > 0).all()
    assert r.summary["replans"] >= 1 and len(r.plans) >= 1


def test_the_committed_prefix_always_ends_at_a_safe_stop(small_drive):
    checked = 0
    for c, doc in zip(small_drive.cycles, small_drive.maps):
        end = c.get("commit_end")
        if end is None:
            continue
        scenario = _scenario(dict(doc, start=end["state"]))
        stop = braking_path(MODEL, end["state"])
        assert scenario.is_valid(stop[:, :2]).all(), f"cycle {c['cycle']}: the braking path from the commit end " \
                                                      "meets the map"
        checked += 1
    assert checked >= 3


def test_a_walled_off_world_ends_standing_still_and_collision_free():
    r = drive(_scenario(WALLED), QUICK, seed=1, model=MODEL, conformal=CONFORMAL)
    assert r.status == "stopped_no_route", r.status
    assert r.summary["collisions"] == 0
    assert r.true_path[-1, 1] < 2.0 - 0.2                         # on its side of the wall
    assert abs(r.true_path[-1, 4]) < 0.02                         # standing
    assert (_scenario(r.world).sdf(r.true_path[:, 1:3]) > 0).all()


def test_the_same_seed_gives_the_same_drive_json(small_drive, tmp_path):
    again = drive(_scenario(SMALL), QUICK, seed=3, model=MODEL, conformal=CONFORMAL)
    a = json.loads(json.dumps(without_measured(drive_document(small_drive))))
    b = json.loads(json.dumps(without_measured(drive_document(again))))
    assert a == b
    other = drive(_scenario(SMALL), QUICK, seed=4, model=MODEL, conformal=CONFORMAL)
    assert without_measured(drive_document(other))["true_path"] != a["true_path"]  # the seed matters


def test_drive_json_has_the_documented_keys(small_drive, tmp_path):
    path = write_drive_json(tmp_path / "drive.json", small_drive, "small-drive")
    doc = json.loads(path.read_text())
    for key in ("status", "world", "true_path", "cycles", "summary"):
        assert key in doc
    assert np.asarray(doc["true_path"]).shape[1] == 5
    for key in ("collisions", "replans", "time_to_goal_s", "distance_m", "replan_latency_s", "waited_cycles",
                "path_flips"):
        assert key in doc["summary"]
    assert set(doc["summary"]["replan_latency_s"]) >= {"p50", "p99"}
    c = doc["cycles"][0]
    for key in ("t", "true_pose", "believed_pose", "plan_status", "predicted_collision_probability", "replanned",
                "reason", "latency"):
        assert key in c
    assert set(c["latency"]) >= {"capture_s", "perceive_s", "check_s", "plan_s"}
    _scenario(doc["world"])  # the world is a scenario document in the file format


def test_an_obstacle_dropped_across_the_plan_triggers_a_replan_that_avoids_it():
    m = _Mission(_scenario(dict(SMALL, obstacles=[])), QUICK, 2, None, MODEL, CONFORMAL, None)
    k = 0
    while m.route is None or m.route.t_start > m.t:
        m.cycle(k)
        k += 1
    ahead = m.route.rows(m.t + QUICK.commit_s + 0.5)
    assert len(ahead) > 10, "the plan should still have a way to go"
    rock = ahead[len(ahead) // 2, 1:3]
    doc = m.world.to_dict()
    doc["obstacles"] = [{"circle": {"center": rock.tolist(), "radius": 0.25}, "sigma": 0.02}]
    m.world = _scenario(doc)
    before = m.route
    m.cycle(k)
    rec = m.cycles[-1]
    assert rec["replanned"], rec
    assert m.route is not before
    new_ahead = m.route.rows(m.t)
    assert (m.world.sdf(new_ahead[:, 1:3]) > 0.05).all(), "the new route passes the dropped rock with a margin"
    assert rec["reason"], "the replan says why"


def test_the_costmap_peer_plans_on_an_inflated_grid_and_drives():
    planner, options = drive_planner("costmap", QUICK, MODEL, CONFORMAL)
    assert isinstance(planner, CostmapPlanner)
    scenario = _scenario(SMALL)
    centres, cost = planner.costs(scenario)
    lethal = cost >= 254
    from_rock = np.hypot(*(centres - [2.2, 1.45]).transpose(2, 0, 1))
    x, y = centres[..., 0], centres[..., 1]
    in_workspace = (x > 0.25) & (x < 4.25) & (y > 0.25) & (y < 2.75)  # the disc inside the workspace
    assert lethal[from_rock < 0.3 + 0.2 - 0.05].all()                  # the disc meets the rock: lethal
    assert not lethal[in_workspace & (from_rock > 0.3 + 0.2 + 0.05)].any()
    graded = in_workspace & (from_rock > 0.55) & (from_rock < 0.3 + 0.2 + 0.55)
    assert (cost[graded] > 0).all() and (cost[graded] < 253).all()     # inflated: graded, decaying with distance
    assert (cost[in_workspace & (from_rock > 0.3 + 0.2 + 0.56)] == 0).all()
    outcome = planner.plan(scenario, 0.0, None, 0)
    assert outcome.route is not None
    assert scenario.is_valid(outcome.route.dense[:, 1:3]).all()
    assert np.hypot(*(outcome.route.dense[-1, 1:3] - scenario.goal[:2])) < scenario.goal_tolerance_position


def test_the_oracle_knows_the_world_and_never_captures():
    planner, options = drive_planner("oracle", QUICK, MODEL, CONFORMAL)
    assert options.knowledge == "world"
    r = drive(_scenario(SMALL), options, seed=3, planner=planner, model=MODEL, conformal=CONFORMAL)
    assert r.status == "reached" and not r.captures


@pytest.mark.parametrize("overrides, needle", [
    ({"commit_s": 0.5, "cycle_s": 1.0}, "commit_s"),
    ({"cycle_s": -1.0}, "cycle_s"),
    ({"capture_every": 0}, "capture_every"),
    ({"terrain": "mud"}, "terrain"),
])
def test_bad_options_give_one_clear_error(overrides, needle):
    with pytest.raises(ValueError, match=needle):
        DriveOptions(**overrides)


@pytest.mark.parametrize("argv, needle", [
    (["--commit", "0.5"], "--commit"),
    (["--cycle", "-2"], "--cycle"),
    (["--risk-budget", "2"], "--risk-budget"),
    (["--terrain", "mud"], "invalid choice"),
])
def test_the_cli_refuses_bad_options_with_exit_2(argv, needle, tmp_path):
    p = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "drive", "paper", "--out", str(tmp_path / "o"),
                        *argv], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr and "Traceback" not in p.stderr


def test_the_cli_writes_the_drive_and_its_bag_at_version_8(tmp_path):
    pytest.importorskip("rosbags")
    scenario = tmp_path / "small.yaml"
    import yaml
    scenario.write_text(yaml.safe_dump(SMALL))
    out, bag = tmp_path / "out", tmp_path / "drive.mcap"
    p = subprocess.run([sys.executable, "-m", "riskplan.cli.main", "drive", str(scenario), "--out", str(out),
                        "--seed", "3", "--max-time", "60", "--first-iterations", "3000", "--replan-iterations", "800",
                        "--bag", str(bag), "--animation", "drive.gif", "--no-progress"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    doc = json.loads((out / "drive.json").read_text())
    assert doc["status"] == "reached"
    assert (out / "drive.png").stat().st_size > 0 and (out / "drive.gif").stat().st_size > 0
    meta = yaml.safe_load((tmp_path / "drive" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 8
    from rosbags.highlevel import AnyReader

    from riskplan.ros import typestore
    from riskplan.ros.drive_bag import TOPICS

    with AnyReader([tmp_path / "drive"], default_typestore=typestore()) as reader:
        counts = {}
        for conn, _, _ in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert counts[TOPICS["odom_true"][0]] == len(doc["true_path"])
    assert counts[TOPICS["points"][0]] == len(doc["captures"])
    assert counts[TOPICS["plan"][0]] == len(doc["plans"])
    assert counts[TOPICS["map"][0]] == len(doc["cycles"])
