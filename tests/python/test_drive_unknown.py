"""Arrive (issue #40): a drive plans through the space it has not seen and commits only what it has.

- the only route runs through space the first capture cannot see: the drive reaches the goal;
- every committed prefix, checked here independently of the loop, keeps the rover disc out of the unknown space
  of the map it was committed on, and so does its braking path (integrated by the JAX twin);
- a real dead end is reported as one, with why (and only there: riskplan.driving.recovery.dead_end);
- the price of unseen space is the documented formula, and a bad option value gets one clear error.
"""

from __future__ import annotations

import numpy as np
import pytest

from riskplan.driving import DriveOptions, DrivePlanning, drive
from riskplan.driving.optimism import blocked_prior, rock_cover, unknown_cost_per_m
from riskplan.driving.recovery import dead_end
from riskplan.dynamics import load_conformal, load_model
from riskplan.errors import RiskplanError
from riskplan.planning.grid_route import grid_route
from riskplan.scenario.loader import scenario_from_dict
from test_drive import _clearance

MODEL, CONFORMAL = load_model(), load_conformal()

#: a row of rocks closes the straight way at x = 2.2; the only way round is low down, 60 degrees off the start's
#: heading (the camera sees 55 either side), behind the rocks the first capture does see
SIDE = {"name": "side", "workspace": [5.0, 4.5], "robot": {"radius": 0.2},
        "start": [0.5, 3.7, 0.0, 0.0, 0.0], "goal": [4.5, 3.7, 0.0, 0.0, 0.0], "goal_tolerance": {"position": 0.3},
        "obstacles": [{"circle": {"center": [2.2, 2.0 + 0.7 * k], "radius": 0.2}, "sigma": 0.02} for k in range(4)]}
QUICK = DriveOptions(max_time_s=60.0, planning=DrivePlanning(first_iterations=3000, replan_iterations=800,
                                                             deliberate_iterations=3000))


@pytest.fixture(scope="module")
def side_drive():
    return drive(scenario_from_dict(SIDE, source="test"), QUICK, seed=1, model=MODEL, conformal=CONFORMAL)


def test_the_only_route_runs_through_space_the_first_capture_cannot_see(side_drive):
    r = side_drive
    first = scenario_from_dict(r.maps[0], source="test")
    gap = np.array([[2.2, 0.8]])
    assert first.seen.sdf(gap)[0] > 0 and first.sdf(gap)[0] < 0, "the gap must be unseen at first"
    assert r.status == "reached", [c["reason"] for c in r.cycles]
    assert r.summary["collisions"] == 0
    assert r.summary["optimistic_plans"] >= 1            # it planned through what it had not seen
    assert (scenario_from_dict(r.world).sdf(r.true_path[:, 1:3]) > 0).all()


def _route_at(plans, cycle: int, t_from: float, t_to: float) -> np.ndarray:
    """The route the rover drove from t_from to t_to as it stood at ``cycle``: each time from the plan adopted
    last (at or before that cycle) that starts at or before it (each adoption replaces the route from its
    start on)."""
    rows, covered = [], np.inf
    for p in reversed([p for p in plans if p["cycle"] <= cycle]):
        d = np.asarray(p["dense"])
        keep = d[(d[:, 0] >= max(p["t"], t_from) - 1e-9) & (d[:, 0] <= min(covered, t_to) + 1e-9)]
        rows.append(keep)
        covered = min(covered, p["t"])
        if covered <= t_from + 1e-9:
            break
    return np.vstack(rows) if rows else np.zeros((0, 6))


def _outside(points: np.ndarray, polygon, radius: float) -> bool:
    """Whether the disc of ``radius`` at each point keeps off the convex polygon (test_drive's exact distances)."""
    return _clearance(np.asarray(points, dtype=float), {"polygon": polygon}) >= radius - 1e-9


def test_the_committed_prefix_never_enters_unknown_space(side_drive):
    import jax.numpy as jnp

    from riskplan.dynamics.model_jax import JaxRover, rollout

    rover = JaxRover.from_model(MODEL)
    steps = int(round(1.5 / MODEL.rover.dt))
    r = side_drive
    checked = 0
    for c, doc in zip(r.cycles, r.maps):
        end = c.get("commit_end")
        if end is None:
            continue
        prefix = _route_at(r.plans, c["cycle"], c["t"], end["t"])
        stop = np.asarray(rollout(rover, jnp.asarray(end["state"]), jnp.zeros((steps, 2)), jnp.zeros(2)))[:, :2]
        for ob in doc["obstacles"]:
            if ob.get("kind") != "unknown":
                continue
            assert _outside(prefix[:, 1:3], ob["polygon"], doc["robot"]["radius"]), \
                f"cycle {c['cycle']}: the committed prefix enters unseen space {ob['polygon']}"
            assert _outside(stop, ob["polygon"], doc["robot"]["radius"]), \
                f"cycle {c['cycle']}: the braking path from the committed end enters unseen space"
        checked += len(prefix) > 1
    assert checked >= 10


def test_a_dead_end_is_one_only_when_no_grid_route_crosses_seen_free_and_unknown_space():
    walled = dict(SIDE, obstacles=[{"polygon": [[2.0, 0.0], [2.4, 0.0], [2.4, 4.5], [2.0, 4.5]], "sigma": 0.02}])
    assert "no way" in dead_end(scenario_from_dict(walled))
    # unseen space is passable to the test: the same wall half unseen leaves a way
    half = dict(walled, obstacles=[{"polygon": [[2.0, 2.0], [2.4, 2.0], [2.4, 4.5], [2.0, 4.5]], "sigma": 0.02},
                                   {"polygon": [[2.0, 0.0], [2.4, 0.0], [2.4, 2.0], [2.0, 2.0]], "sigma": 0.05,
                                    "kind": "unknown"}])
    assert dead_end(scenario_from_dict(half)) == ""
    assert not grid_route(scenario_from_dict(half), unknown="blocked").found
    r = grid_route(scenario_from_dict(SIDE), clearance_m=0.05)
    assert r.found and r.path[:, 1].min() < 2.0 - 0.2 - 0.05 + 0.1   # round the bottom of the rocks
    assert r.length_m >= np.hypot(*(np.array(SIDE["goal"][:2]) - SIDE["start"][:2]))


def test_the_price_of_unseen_space_is_the_documented_formula():
    planning = DrivePlanning(rock_cover=0.15, unknown_detour_m=2.0)
    scenario = scenario_from_dict(SIDE)
    assert unknown_cost_per_m(planning, scenario, 0.5, 0.2) == pytest.approx(0.15 * 2.0 * 0.2 / 0.5)
    # the map's own estimate: seen rock area over seen area, within its range
    rho = rock_cover(scenario)
    assert rho == pytest.approx(4 * np.pi * 0.2 ** 2 / (5.0 * 4.5))
    assert unknown_cost_per_m(DrivePlanning(), scenario, 0.5, 0.2) == pytest.approx(rho * 2.0 * 0.2 / 0.5)
    assert blocked_prior(0.15, 5.0, 0.125) == pytest.approx(1 - 0.85 ** 20)   # the 4% clear


@pytest.mark.parametrize("overrides, needle", [({"unknown": "maybe"}, "unknown must be one of"),
                                               ({"rock_cover": 1.5}, "rock_cover"),
                                               ({"unknown_detour_m": -1.0}, "unknown_detour_m")])
def test_bad_unknown_space_options_give_one_clear_error(overrides, needle):
    with pytest.raises((RiskplanError, ValueError), match=needle):
        DrivePlanning(**overrides)


def test_the_unknown_crossing_figure_shows_a_route_that_does_cross_unknown_space(side_drive, tmp_path):
    from dataclasses import replace

    from riskplan.viz.drive_plot import first_unknown_crossing, save_unknown_crossing_figure

    r = side_drive
    i, k = first_unknown_crossing(r)
    route = np.asarray(r.plans[i]["dense"])[:, 1:3]
    unknown = [ob["polygon"] for ob in r.maps[k]["obstacles"] if ob.get("kind") == "unknown"]
    # checked here against that cycle's map: the route's rover disc does meet unseen space
    assert any(not _outside(route, poly, r.maps[k]["robot"]["radius"]) for poly in unknown)
    out = save_unknown_crossing_figure(r, tmp_path / "unknown.png")
    assert out is not None and out.stat().st_size > 10_000
    seen_only = replace(r, cycles=tuple({**c, "plan_info": {**(c.get("plan_info") or {}), "unknown_m": 0.0}}
                                        for c in r.cycles))
    assert first_unknown_crossing(seen_only) is None
    assert save_unknown_crossing_figure(seen_only, tmp_path / "none.png") is None
    assert not (tmp_path / "none.png").exists()
