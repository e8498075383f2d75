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
from riskplan.driving import DriveOptions, DrivePlanning, drive
from riskplan.driving.loop import Mission
from riskplan.driving.peers import CostmapPlanner, drive_planner
from riskplan.driving.record import drive_document, without_measured, write_drive_json
from riskplan.driving.rover import braking_path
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
    # the tolerance, plus 3 sigma of the localisation drift over the ~3.5 m driven
    assert np.hypot(*(r.true_path[-1, 1:3] - goal)) < 0.3 + 3 * QUICK.drift_per_m * 3.5
    # the rover went around the rock it could not see at first, never through it
    world = _scenario(r.world)
    assert (world.sdf(r.true_path[:, 1:3]) > 0).all()
    assert r.summary["replans"] >= 1 and len(r.plans) >= 1


def test_the_committed_prefix_always_ends_at_a_safe_stop(small_drive):
    """Checked another way than the loop does: the braking path from each committed end is integrated by the
    JAX twin of the model (riskplan.dynamics.model_jax), and held clear of every obstacle of that cycle's map by
    the rover disc (exact distances to the map's circles and polygons, computed here)."""
    import jax.numpy as jnp

    from riskplan.dynamics.model_jax import JaxRover, rollout

    rover = JaxRover.from_model(MODEL)
    steps = int(round(1.5 / MODEL.rover.dt))
    checked = 0
    for c, doc in zip(small_drive.cycles, small_drive.maps):
        end = c.get("commit_end")
        if end is None:
            continue
        stop = np.asarray(rollout(rover, jnp.asarray(end["state"]), jnp.zeros((steps, 2)), jnp.zeros(2)))[:, :2]
        for ob in doc["obstacles"]:
            assert _clearance(stop, ob) >= doc["robot"]["radius"] - 1e-9, f"cycle {c['cycle']}: the braking path " \
                                                                           f"from the commit end meets {ob}"
        checked += 1
    assert checked >= 3


def _clearance(points: np.ndarray, ob: dict) -> float:
    """The smallest distance (m) of points (N, 2) to a circle or convex polygon of a scenario document, 0 inside."""
    if "circle" in ob:
        c = np.asarray(ob["circle"]["center"])
        return float(max(0.0, (np.hypot(*(points - c).T) - ob["circle"]["radius"]).min()))
    v = np.asarray(ob["polygon"], dtype=float)
    best = np.inf
    for p in points:
        a, b = v, np.roll(v, -1, axis=0)
        t = np.clip(np.einsum("ij,ij->i", p - a, b - a) / np.einsum("ij,ij->i", b - a, b - a), 0.0, 1.0)
        d = np.hypot(*(p - (a + t[:, None] * (b - a))).T).min()
        cross = (b - a)[:, 0] * (p - a)[:, 1] - (b - a)[:, 1] * (p - a)[:, 0]
        inside = (cross >= 0).all() or (cross <= 0).all()
        best = min(best, 0.0 if inside else d)
    return float(best)


def test_a_walled_off_world_ends_standing_still_and_collision_free():
    r = drive(_scenario(WALLED), QUICK, seed=1, model=MODEL, conformal=CONFORMAL)
    assert r.status == "stopped_no_route", r.status
    assert "no way through seen-free and unknown space" in r.summary["dead_end"]  # a real dead end, and why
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


def test_drive_json_has_the_documented_keys_and_values_that_agree(small_drive, tmp_path):
    path = write_drive_json(tmp_path / "drive.json", small_drive, "small-drive")
    doc = json.loads(path.read_text())
    for key in ("status", "world", "true_path", "cycles", "summary"):
        assert key in doc
    true = np.asarray(doc["true_path"])
    assert true.shape[1] == 5 and doc["controller_dt_s"] == pytest.approx(MODEL.rover.dt)
    s, cycles = doc["summary"], doc["cycles"]
    # the summary agrees with the records it sums up, recomputed here
    assert s["collisions"] == 0 and doc["status"] == "reached"
    assert s["replans"] == sum(c["replanned"] for c in cycles) >= 1
    assert s["cycles"] == len(cycles) and s["captures"] == len(doc["captures"])
    assert s["time_to_goal_s"] == pytest.approx(cycles[-1]["t"] + QUICK.cycle_s)
    assert s["distance_m"] == pytest.approx(np.hypot(*np.diff(true[:, :2], axis=0).T).sum(), rel=1e-9)
    assert s["goal_error_m"] == pytest.approx(np.hypot(*(true[-1, :2] - np.array(SMALL["goal"][:2]))), abs=1e-9)
    assert s["waited_cycles"] == sum(c["waited"] for c in cycles) and s["path_flips"] == sum(c["flip"] for c in cycles)
    for key in ("replan_latency_s", "plan_latency_s", "cycle_latency_s", "charged_latency_s"):
        lat = s[key]
        assert set(lat) == {"p50", "p99", "n"} and (lat["n"] == 0 or 0 <= lat["p50"] <= lat["p99"])
    assert s["charged_latency_s"]["n"] == s["replans"]
    # the clock charges each plan its perception (perceive_s) and its iterations; recoveries add their own
    replanned = [c for c in cycles if c["replanned"]]
    charged = [c["charged_s"] - QUICK.perceive_s - c["plan_info"]["iterations"] * QUICK.planning.iteration_s
               for c in replanned]
    assert QUICK.perceive_s > 0 and min(charged) == pytest.approx(0.0, abs=1e-9) and min(charged) >= -1e-9
    assert len(s["predicted_collision_probability"]) == sum(c["plan_status"] in ("replanned", "view") for c in cycles)
    assert all(0.0 <= p <= QUICK.planning.risk_budget for p in s["predicted_collision_probability"])
    for i, c in enumerate(cycles):
        assert c["cycle"] == i and c["t"] == pytest.approx(i * QUICK.cycle_s)
        assert c["plan_status"] in ("none", "kept", "replanned", "view", "stopping")
        assert bool(c["reason"]) == c["replanned"]   # a replan says why, and only a replan
        assert set(c["latency"]) >= {"capture_s", "perceive_s", "check_s", "plan_s", "replan_s"}
        assert all(v >= 0 for v in c["latency"].values())
    _scenario(doc["world"])  # the world is a scenario document in the file format


def test_an_obstacle_dropped_across_the_plan_triggers_a_replan_that_avoids_it():
    m = Mission(_scenario(dict(SMALL, obstacles=[])), QUICK, 2, model=MODEL, conformal=CONFORMAL)
    k = 0
    while m.state.route is None or m.state.route.t_start > m.state.t:
        m.cycle(k)
        k += 1
    ahead = m.state.route.rows(m.state.t + QUICK.commit_s + 0.5)
    assert len(ahead) > 10, "the plan should still have a way to go"
    rock = ahead[len(ahead) // 2, 1:3]
    doc = m.state.world.to_dict()
    doc["obstacles"] = [{"circle": {"center": rock.tolist(), "radius": 0.25}, "sigma": 0.02}]
    m.set_world(_scenario(doc))
    before = m.state.route
    m.cycle(k)
    rec = m.trace.cycles[-1]
    assert rec.replanned, rec
    assert m.state.route is not before
    new_ahead = m.state.route.rows(m.state.t)
    assert (m.state.world.sdf(new_ahead[:, 1:3]) > 0.05).all(), "the new route passes the dropped rock with a margin"
    assert rec.reason is not None and rec.reason_text, "the replan says why"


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
    # its check passes its own route and refuses one through the rock, saying why (a lethal cell)
    assert planner.check(outcome.route.dense, scenario).ok
    through = np.column_stack([np.arange(5) * 0.1, np.linspace(1.2, 3.2, 5), np.full(5, 1.45), np.zeros((5, 3))])
    refused = planner.check(through, scenario)
    assert not refused.ok and refused.refusal.value == "meets_map" and "lethal" in refused.reason


def test_the_oracle_knows_the_world_and_never_captures():
    planner, options = drive_planner("oracle", QUICK, MODEL, CONFORMAL)
    assert options.knowledge == "world"
    r = drive(_scenario(SMALL), options, seed=3, planner=planner, model=MODEL, conformal=CONFORMAL)
    assert r.status == "reached" and not r.captures
    # its map is the world, each boundary at the sigma floor widened by the drift over its distance from the start
    from riskplan.perception.uncertainty import SigmaRule
    from riskplan.scenario.model import core_shape
    rule, start = SigmaRule(), np.array(SMALL["start"][:2])
    planned, true = r.final_map["obstacles"], r.world["obstacles"]
    assert len(planned) == len(true) >= 1
    for ob, w in zip(planned, true):
        d = max(0.0, core_shape(w).signed_distance(start))
        assert d > 1.0 and ob["sigma"] == pytest.approx(np.hypot(rule.sigma_floor, rule.drift_per_m * d), rel=1e-12)
    # nothing perceived, nothing charged for perception: the cheapest plan costs its iterations alone
    extra = [c["charged_s"] - c["plan_info"]["iterations"] * QUICK.planning.iteration_s
             for c in r.cycles if c["replanned"]]
    assert extra and min(extra) == pytest.approx(0.0, abs=1e-9)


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
    (["--perceive-time", "-0.1"], "--perceive-time"),
    (["--deliberate-again", "-1"], "--deliberate-again"),
    (["--deliberate-again-seen", "-1"], "--deliberate-again-seen"),
    (["--view-clearance", "-0.1"], "--view-clearance"),
    (["--rock-cover", "1.5"], "--rock-cover"),
    (["--unknown-detour", "-2"], "--unknown-detour"),
    (["--unknown", "free"], "invalid choice"),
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


def test_a_budget_no_route_can_meet_ends_stopped_budget_standing_and_safe():
    """The oracle's map, a budget of 1e-12 and no recoveries: every route to the goal found is refused for its
    risk, so after stop_after cycles without a plan the rover stops with stopped_budget where it stands."""
    # a 1.9 m wide strip with the rock in its middle: any route passes it within 0.25 m (12 sigma at the oracle's
    # 2 cm), and the tracking spread puts that above 1e-12 whatever route AO-RRT finds
    strip = dict(SMALL, workspace=[4.5, 1.9], start=[0.5, 0.95, 0.0, 0.0, 0.0], goal=[4.0, 0.95, 0.0, 0.0, 0.0],
                 obstacles=[{"circle": {"center": [2.2, 0.95], "radius": 0.3}, "sigma": 0.02}])
    tight = DriveOptions(max_time_s=30.0, knowledge="world",
                         planning=DrivePlanning(first_iterations=3000, replan_iterations=800, risk_budget=1e-12))
    m = Mission(_scenario(strip), tight, 3, model=MODEL, conformal=CONFORMAL, recoveries=())
    k = 0
    while m.cycle(k):
        k += 1
    r = m.result()
    assert r.status == "stopped_budget", r.status
    assert len(r.cycles) == tight.stop_after and r.summary["collisions"] == 0 and abs(r.true_path[-1, 4]) < 0.02
    refused = [c["plan_info"].get("refused", "") for c in r.cycles]
    assert all("over the risk budget" in why for why in refused), refused
    assert all(1e-12 < c["plan_info"]["collision_probability"] < 1 for c in r.cycles)
    assert not r.plans   # no refused route was ever adopted


def test_a_prior_map_is_planned_on_from_the_first_cycle():
    options = DriveOptions(max_time_s=60.0, knowledge="prior", prior_sigma_m=0.1,
                           planning=DrivePlanning(first_iterations=3000, replan_iterations=800))
    r = drive(_scenario(SMALL), options, seed=3, model=MODEL, conformal=CONFORMAL)
    assert r.status == "reached" and r.summary["collisions"] == 0
    first = r.maps[0]["obstacles"]
    assert not any(o.get("kind") == "unknown" for m in r.maps for o in m["obstacles"])   # a prior: nothing unseen
    prior = [o for o in first if "circle" in o and np.hypot(*(np.array(o["circle"]["center"]) - [2.2, 1.45])) < 0.1]
    assert prior and prior[0]["sigma"] >= np.hypot(0.02, 0.1) - 1e-9   # the prior's sigma, grown in quadrature


@pytest.mark.parametrize("name", ["once"])
def test_the_once_peer_drives_the_small_world(name):
    planner, options = drive_planner(name, QUICK, MODEL, CONFORMAL)
    r = drive(_scenario(SMALL), options, seed=3, planner=planner, model=MODEL, conformal=CONFORMAL)
    assert r.planner == name and r.summary["collisions"] == 0 and r.status == "reached", r.status
    if name == "once":   # one plan, driven to its end unchecked, on the first perception
        assert r.summary["replans"] == 1 and len(r.plans) == 1
        assert all(c["predicted_collision_probability"] is None for c in r.cycles[1:])
    else:
        assert r.summary["replans"] >= 1


def test_improvement_tries_keep_the_old_route_unless_cheaper_by_the_flip_margin():
    never = DriveOptions(max_time_s=60.0, planning=DrivePlanning(first_iterations=3000, replan_iterations=800,
                                                                 improve_every=2, flip_margin=1.0))
    r = drive(_scenario(SMALL), never, seed=3, model=MODEL, conformal=CONFORMAL)
    tries = [c for c in r.cycles if c["reason"] == "improvement"]
    assert tries, "improve_every 2 tries on every second cycle the route holds"
    assert all(c["cycle"] % 2 == 0 for c in tries)
    # a margin of 1 asks for a route cheaper than nothing: every try keeps the old one, cheaper or not (the new
    # route refused on its own check keeps it too)
    assert all(c["plan_status"] == "kept" for c in tries)
    kept_old = [c for c in tries if "kept_old" in c["plan_info"]]
    assert kept_old and all("refused" in c["plan_info"] for c in tries if c not in kept_old)
    assert any(c["plan_info"]["cost"] < c["plan_info"].get("previous_cost", 0.0) for c in kept_old)
    assert r.status == "reached" and not any(c["flip"] for c in tries)   # no improvement try flipped sides


def test_the_ground_changes_under_the_rover_when_told():
    options = DriveOptions(max_time_s=12.0, terrain_after="sand", terrain_change_s=3.0,
                           planning=DrivePlanning(first_iterations=3000, replan_iterations=800))
    r = drive(_scenario(SMALL), options, seed=3, model=MODEL, conformal=CONFORMAL)
    changed = [c for c in r.cycles if c.get("terrain_change")]
    assert len(changed) == 1 and changed[0]["terrain_change"] == "sand" and changed[0]["t"] == pytest.approx(3.0)
    assert r.summary["terrain"] == "training"


def test_riskplan_drive_is_the_function_the_docs_call():
    import riskplan as rp

    assert rp.drive is drive and callable(rp.drive) and rp.DriveOptions is DriveOptions
