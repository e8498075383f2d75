"""The next best view (riskplan.perception.next_view) and the exploration loop (riskplan.perception.explore):
on an open field seen by a short-range sensor from the start, the view lies where the seen space ends on the
way to the goal; exploring from there captures again until the seen space holds a route, and the planner
finds it; a route already seen needs no view; views next to earlier origins are refused; bad options and a
perception without unknown space are clear errors."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

import riskplan
from riskplan.perception import PerceptionOptions, StereoSensor, UnknownSpaceOptions, perceive, simulate_cloud
from riskplan.perception.explore import explore
from riskplan.perception.next_view import NextViewOptions, next_best_view, route_view
from riskplan.perception.pipeline import to_scenario_dict

SENSOR = StereoSensor(azimuth_step_deg=0.5, elevation_step_deg=0.5, max_range=4.0)   # sees about 3.9 m


def _field(obstacles=()):
    return riskplan.scenario_from_dict({
        "name": "field", "workspace": [12.0, 4.0], "robot": {"radius": 0.2}, "start": [1.0, 2.0, 0, 0, 0],
        "goal": [11.0, 2.0, 0, 0, 0], "goal_tolerance": {"position": 0.25}, "obstacles": list(obstacles)})


def _capture(truth):
    k = itertools.count(1)
    return lambda o: simulate_cloud(truth, replace(SENSOR, origin=tuple(map(float, o))), seed=next(k))


def _seen_from(truth, origins, options=PerceptionOptions()):
    origins = np.atleast_2d(origins)
    res = perceive(simulate_cloud(truth, SENSOR, seed=1, origins=origins), origins, options)
    doc = to_scenario_dict(res, "p", truth.start, truth.goal, truth.robot_radius, list(truth.workspace),
                           truth.goal_tolerance_position)
    return res, riskplan.scenario_from_dict(doc, source="perceived")


def test_the_view_is_where_the_seen_space_ends_on_the_way_to_the_goal():
    truth = _field()
    res, seen = _seen_from(truth, [1.0, 2.0, 0.6])
    plan = next_best_view(res, seen)
    assert not plan.route_seen and plan.view is not None
    assert 3.0 < plan.view[0] < 5.0 and abs(plan.view[1] - 2.0) < 0.5, plan.view   # ahead, toward the goal
    assert seen.sdf(plan.view[None])[0] >= NextViewOptions().clearance_m        # reachable: clear on the map
    # the 8-connected grid route to the view, on open ground nearly straight (measured 0.7% over the line)
    assert plan.drive_m == pytest.approx(np.linalg.norm(plan.view - truth.start[:2]), rel=0.02)
    # the rest of the optimistic route, up to about the goal, is unknown
    assert 0.8 * (truth.goal[0] - plan.view[0]) - 1.0 < plan.unknown_ahead_m <= truth.goal[0] - plan.view[0]


def test_exploring_captures_until_the_seen_space_holds_a_route_and_the_planner_finds_it():
    truth = _field([{"circle": {"center": [6.0, 2.0], "radius": 0.4}, "sigma": 0.05}])
    s, g = truth.start, truth.goal
    kwargs = dict(robot_radius=truth.robot_radius, workspace=truth.workspace,
                  goal_tolerance=truth.goal_tolerance_position)
    stuck = explore(_capture(truth), [[s[0], s[1], 0.6]], "p", s, g, max_views=0, **kwargs)
    assert not stuck.route_seen and stuck.views_taken == 0 and len(stuck.origins) == 1
    assert not riskplan.plan(riskplan.scenario_from_dict(stuck.scenario), refiner="none",
                             aorrt={"seed": 1, "max_iterations": 3000, "time_limit": 60.0}).has_solution
    ex = explore(_capture(truth), [[s[0], s[1], 0.6]], "p", s, g, max_views=6, **kwargs)
    assert ex.route_seen and 2 <= ex.views_taken <= 6
    assert len(ex.origins) == 1 + ex.views_taken
    assert np.all(np.diff(ex.origins[:, 0]) > 1.0)          # each view further along toward the goal
    assert np.allclose(ex.origins[:, 2], 0.6)
    # the rock on the way was seen, not only bounded by unknown space
    assert min(np.linalg.norm(o.footprint.center - [6.0, 2.0]) for o in ex.perception.obstacles) < 0.15
    found = riskplan.plan(riskplan.scenario_from_dict(ex.scenario), refiner="none",
                          aorrt={"seed": 1, "max_iterations": 3000, "time_limit": 60.0})
    assert found.has_solution
    assert truth.sdf(found.final.dense[:, 1:3]).min() > 0    # and it is clear of the true rock


def test_a_route_already_seen_needs_no_view():
    truth = _field()
    res, seen = _seen_from(truth, [[1.0, 2.0, 0.6], [4.5, 2.0, 0.6], [8.0, 2.0, 0.6], [11.0, 2.0, 0.6]])
    plan = next_best_view(res, seen)
    assert plan.route_seen and plan.view is None


def test_views_next_to_earlier_origins_are_refused():
    truth = _field()
    res, seen = _seen_from(truth, [1.0, 2.0, 0.6])
    plan = next_best_view(res, seen, NextViewOptions(min_spacing_m=20.0, max_tries=3))
    assert not plan.route_seen and plan.view is None and "earlier origins" in plan.reason


def test_bad_options_and_no_unknown_space_are_clear_errors():
    with pytest.raises(ValueError, match="unknown_cost"):
        NextViewOptions(unknown_cost=0.5)
    with pytest.raises(ValueError, match="max_tries"):
        NextViewOptions(max_tries=0)
    truth = _field()
    res, seen = _seen_from(truth, [1.0, 2.0, 0.6], PerceptionOptions(unknown=UnknownSpaceOptions(enabled=False)))
    with pytest.raises(ValueError, match="without unknown space"):
        next_best_view(res, seen)
    with pytest.raises(ValueError, match="max_views"):
        explore(_capture(truth), [[1.0, 2.0, 0.6]], "p", truth.start, truth.goal, robot_radius=0.2,
                workspace=truth.workspace, max_views=-1)


def _two_wedges():
    """A perception whose two origins, at start (1, 3) and goal (9, 3), each saw 1.5 m around them and a
    6 m wedge toward the bottom middle: the seen route is a dog-leg through (5, 1); the straight line is
    unknown from x = 2.5 to 7.5."""
    from riskplan.perception.pipeline import PerceptionResult
    from riskplan.perception.visibility import Visibility

    bearings = (np.arange(3600) + 0.5) / 3600 * 2 * np.pi - np.pi
    def ranges(lo_deg, hi_deg):
        b = np.rad2deg(bearings) % 360
        return np.where((b >= lo_deg % 360) & (b <= hi_deg % 360), 6.0, 1.5)
    vis = Visibility(np.array([[1.0, 3.0], [9.0, 3.0]]), np.stack([bearings, bearings]),
                     np.stack([ranges(300, 340), ranges(200, 240)]))
    res = PerceptionResult((), None, 0, 0, 0, 0, 0.0, np.array([[0.0, 0.0], [10.0, 6.0]]), vis)
    doc = to_scenario_dict(res, "p", [1.0, 3.0, 0, 0, 0], [9.0, 3.0, 0, 0, 0], 0.2, [10.0, 6.0], 0.25)
    return res, riskplan.scenario_from_dict(doc, source="two wedges")


def test_settle_looks_again_where_a_shorter_route_through_unknown_space_leaves_the_seen_one():
    res, seen = _two_wedges()
    assert next_best_view(res, seen).route_seen                     # the dog-leg is a seen route
    # the straight line (8 m, 5 m of it unknown) against the dog-leg (about 9 m): at unknown_cost 1 it is shorter
    assert next_best_view(res, seen, NextViewOptions(unknown_cost=1.0)).view is None   # not settle: no view
    plan = next_best_view(res, seen, NextViewOptions(unknown_cost=1.0, settle=True))
    assert plan.route_seen and plan.view is not None
    assert 1.5 < plan.view[0] < 2.6 and abs(plan.view[1] - 3.0) < 0.3, plan.view   # where the line leaves the disc
    assert plan.unknown_ahead_m > 3.5
    # at the default unknown_cost 2 the dog-leg is the optimistic route too: nothing to settle
    settled = next_best_view(res, seen, NextViewOptions(settle=True))
    assert settled.route_seen and settled.view is None and "optimistic route lies in the seen space" in settled.reason


def _line(y, x0=1.0, x1=11.0, n=200):
    return np.stack([np.linspace(x0, x1, n), np.full(n, y)], axis=1)


def test_route_view_looks_before_the_route_skims_unknown_space():
    res, seen = _two_wedges()
    inside = np.stack([np.linspace(1.0, 1.6, 20), np.full(20, 3.0)], axis=1)   # in the start's seen disc
    keep = route_view(res, seen, inside)
    assert keep.view is None and "keeps" in keep.reason
    straight = _line(3.0, 1.0, 9.0)                       # into the unknown middle
    n = len(res.obstacles)
    first = np.argmax(seen.sdf(straight, per_obstacle=True)[:, n:].min(axis=1) < NextViewOptions().skim_m)
    skim_x = straight[first, 0]
    plan = route_view(res, seen, straight, NextViewOptions(min_spacing_m=0.0))
    assert plan.view is not None and plan.view[1] == pytest.approx(3.0)
    assert plan.view[0] == pytest.approx(skim_x - 1.0, abs=1e-9) and plan.drive_m == pytest.approx(skim_x - 2.0)
    assert plan.unknown_ahead_m > 4.0                     # the stretch it skims runs to near the goal's seen disc
    # 1 m before, and half of it, lie within 1 m of the start's origin: the view moves to the stretch itself
    spaced = route_view(res, seen, straight)
    assert spaced.view[0] == pytest.approx(skim_x, abs=1e-9)
    assert np.min(np.linalg.norm(res.visibility.origins - spaced.view, axis=1)) >= 1.0
    none = route_view(res, seen, straight, NextViewOptions(min_spacing_m=20.0))
    assert none.view is None and "from nearby already" in none.reason
    with pytest.raises(ValueError, match="route"):
        route_view(res, seen, straight[:1])
    with pytest.raises(ValueError, match="skim_m"):
        NextViewOptions(skim_m=-0.1)


def test_exploring_with_the_planner_looks_where_its_route_skims_unknown_space():
    # four captures see the whole line; the rock above it keeps its surface and its shadow unknown
    truth = _field([{"circle": {"center": [6.0, 3.0], "radius": 0.4}, "sigma": 0.05}])
    s, g = truth.start, truth.goal
    kwargs = dict(robot_radius=truth.robot_radius, workspace=truth.workspace,
                  goal_tolerance=truth.goal_tolerance_position)
    origins = [[1.0, 2.0, 0.6], [4.5, 2.0, 0.6], [8.0, 2.0, 0.6], [11.0, 2.0, 0.6]]
    calls = []

    def route(scenario):
        calls.append(scenario)
        return _line(2.3)                                  # passes the rock's face 0.1 m off, rover disc included

    plain = explore(_capture(truth), origins, "p", s, g, max_views=4, **kwargs)
    assert plain.route_seen and plain.views_taken == 0
    ex = explore(_capture(truth), origins, "p", s, g, max_views=4, route=route, **kwargs)
    assert ex.views_taken == 1 and len(calls) == 2        # looked once; from there every skim was seen nearby
    view = ex.origins[-1]
    assert view[1] == pytest.approx(2.3) and 4.5 < view[0] < 6.0   # on the route, before the rock
    assert "from nearby already" in ex.views[-1].reason
    budget = explore(_capture(truth), origins, "p", s, g, max_views=0, route=route, **kwargs)
    assert budget.views_taken == 0 and len(calls) == 2    # no view left: the planner is not asked
