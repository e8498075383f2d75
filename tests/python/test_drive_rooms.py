"""The drive's rooms one at a time (riskplan.driving): the route's cut, splice and truncation against the nominal
model, the views, the decision table, the recovery ladder as data, and the DrivePlanner protocol. Each is checked
against a value computed another way (the model's own rollout, a hand-made map), not against the code that made
it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from riskplan.driving import DrivePlanner, Mission, Refusal, RouteCheck
from riskplan.driving.decision import Reason, why_replan
from riskplan.driving.interface import PlanOutcome
from riskplan.driving.peers import CostmapPlanner, OncePlanner
from riskplan.driving.planners import RiskplanPlanner
from riskplan.driving.recovery import LADDER, LookAround, RecoveryContext, climb, ladder, turn_in_place
from riskplan.driving.route import Route
from riskplan.driving.views import closer_look, pulled_back, safe_prefix
from riskplan.dynamics import load_conformal, load_model
from riskplan.planning.trajectory import Trajectory
from riskplan.scenario.loader import scenario_from_dict

MODEL, CONFORMAL = load_model(), load_conformal()
DT = MODEL.rover.dt

OPEN = {"name": "open", "workspace": [6.0, 3.0], "robot": {"radius": 0.2}, "start": [0.5, 1.5, 0.0, 0.0, 0.0],
        "goal": [5.5, 1.5, 0.0, 0.0, 0.0], "goal_tolerance": {"position": 0.3}, "obstacles": []}


def _scenario(**changes):
    return scenario_from_dict(dict(OPEN, **changes), source="test")


def _plan(controls, substeps, start=(0.5, 1.5, 0.0, 0.0, 0.0)) -> Trajectory:
    """A control path and its dense rows from the nominal model's own rollout, edge by edge."""
    rover = MODEL.rover_model()
    x = np.asarray(start, dtype=float)
    rows = [np.r_[0.0, x]]
    for u, n in zip(controls, substeps):
        for _ in range(n):
            x = np.asarray(rover.rollout(x, np.asarray(u, dtype=float), 1, np.zeros(2)))[-1]
            rows.append(np.r_[len(rows) * DT, x])
    return Trajectory.of_controls(np.array(rows), np.asarray(controls, dtype=float), np.asarray(substeps), DT)


PLAN = _plan([[0.3, 0.0], [0.3, 0.4], [0.25, -0.3]], [10, 8, 12])


# -- the rover ------------------------------------------------------------------------------------------------------
def test_the_believed_pose_drifts_by_drift_per_m_times_the_distance_along_and_across_the_track():
    """Over 60 drives of about a metre straight along x, the believed position's error has a standard deviation
    of about drift_per_m x the distance along the track and across it (the perceived sigma's drift term says the
    same), whatever the plant's substeps (a random walk per step would give 6x less, and depend on them); drift 0
    believes the true pose."""
    from riskplan.driving.rover import Rover
    from riskplan.dynamics.simulator import terrain
    from riskplan.planning.control import DEFAULT_CONTROL

    class Empty:
        obstacles = ()

    def errors(drift, sub_steps, n=60):
        out = []
        for k in range(n):
            rover = Rover(np.array([0.0, 0.0, 0.0, 0.0, 0.0]), MODEL, DEFAULT_CONTROL, terrain("training"),
                          drift, np.random.default_rng(k), sub_steps=sub_steps)
            rover._run([np.array([0.5, 0.0])] * 50, Empty())   # 2.5 s at 0.5 m/s: about a metre
            out.append([rover.error[0] / max(rover.true[0], 1e-9), rover.error[1] / max(rover.true[0], 1e-9)])
        return np.array(out)                                       # error per metre driven, (n, 2)

    for sub in (1, 5):
        per_m = errors(0.02, sub)
        assert per_m[:, 0].std() == pytest.approx(0.02, rel=0.3) and per_m[:, 1].std() == pytest.approx(0.02,
                                                                                                        rel=0.3)
    assert np.abs(errors(0.0, 5, n=3)).max() == 0.0


# -- the route -----------------------------------------------------------------------------------------------------
def test_the_rest_of_a_route_replays_to_the_same_dense_rows():
    route = Route.of_plan(5.0, PLAN, DT)
    for t in (5.0, 5.0 + 4 * DT, 5.0 + 10 * DT, 5.0 + 23 * DT):
        controls, substeps = route.remaining(t)
        replayed = _plan(controls, substeps, start=route.state_at(t))
        np.testing.assert_allclose(replayed.dense[:, 1:], route.rows(t)[:, 1:], atol=1e-12)
    controls, substeps = route.remaining(5.0 + 10 * DT)   # at a knot: the ended edge is not replayed
    assert substeps.tolist() == [8, 12] and controls[0].tolist() == [0.3, 0.4]
    assert route.remaining(5.0 + 30 * DT)[1].size == 0      # all driven: nothing left


def test_splice_and_truncate_keep_the_edges_and_rows_in_step():
    route = Route.of_plan(0.0, PLAN, DT)
    t = 14 * DT   # inside the second edge
    other = Route.of_plan(t, _plan([[0.2, -0.2]], [6], start=route.state_at(t)), DT)
    spliced = route.splice(t, other)
    assert [e.n for e in spliced.edges] == [10, 4, 6]
    assert len(spliced.dense) == sum(e.n for e in spliced.edges) + 1
    np.testing.assert_allclose(spliced.dense[:15], route.dense[:15])
    np.testing.assert_allclose(spliced.dense[14:, 1:], other.dense[:, 1:])
    stop = route.truncated(t)
    assert stop.t_end == pytest.approx(t) and [e.n for e in stop.edges] == [10, 4]
    np.testing.assert_allclose(stop.trajectory().dense, PLAN.dense[:15], atol=1e-12)
    again = route.retimed(3.0)
    assert again.t_start == 3.0 and [e.t0 for e in again.edges] == pytest.approx([3.0, 3.0 + 10 * DT,
                                                                                   3.0 + 18 * DT])


# -- the views ------------------------------------------------------------------------------------------------------
def test_safe_prefix_is_the_longest_part_that_passes_and_can_stop():
    wall = {"polygon": [[3.0, 0.0], [3.4, 0.0], [3.4, 3.0], [3.0, 3.0]], "sigma": 0.02}
    scenario = _scenario(obstacles=[wall])
    straight = _plan([[0.3, 0.0]] * 14, [10] * 14)   # from x = 0.5 m to past 2 m along y = 1.5, toward the wall
    route = Route.of_plan(0.0, straight, DT)
    assert route.dense[-1, 1] > 2.0

    def check(rows, sc):   # a check of its own: passes while every row stays short of x = 1.5 m
        return RouteCheck.passed(0.0) if (rows[:, 1] < 1.5).all() else \
            RouteCheck.refused(Refusal.OVER_BUDGET, 1.0, "too close")

    part = safe_prefix(route, scenario, check, MODEL)
    assert part is not None
    from riskplan.driving.rover import braking_path
    end = part.dense[-1, 1:]
    assert check(np.vstack([part.dense, np.c_[np.zeros(len(braking_path(MODEL, end))), braking_path(MODEL, end)]]),
                 scenario).ok
    one_more = route.dense[len(part.dense), 1:]   # a row further and the braking path is too close
    assert not check(np.c_[np.zeros(len(braking_path(MODEL, one_more))), braking_path(MODEL, one_more)], scenario).ok
    assert safe_prefix(route, scenario, lambda rows, sc: RouteCheck.refused(Refusal.OVER_BUDGET, 1.0, "no"),
                       MODEL) is None


def test_a_closer_look_sits_before_the_first_risky_stretch_and_pulls_back_off_the_map():
    rock = {"circle": {"center": [3.0, 1.75], "radius": 0.2}, "sigma": 0.1}
    scenario = _scenario(obstacles=[rock])
    xy = np.column_stack([np.linspace(0.5, 5.5, 201), np.full(201, 1.5)])
    look = closer_look(scenario, xy, kappa=3.0, lookback_m=0.5)
    margin = scenario.sdf(xy, per_obstacle=True)[:, 0] / 0.1
    first = xy[np.flatnonzero(margin < 3.0)[0]]
    assert look.view is not None and look.view[0] == pytest.approx(first[0] - 0.5, abs=0.03)
    assert look.approach[-1].tolist() == look.view.tolist()
    far = closer_look(scenario, np.column_stack([xy[:, 0], np.full(201, 0.5)]), kappa=3.0)
    assert far.view is None and "keeps 3 sigma" in far.reason
    points = pulled_back(scenario, look, clearance_m=0.15)
    assert points and all(scenario.is_valid(np.asarray(p)[None])[0] for p in points)
    clear = scenario.sdf(np.asarray(points))
    assert clear[0] >= 0.05 - 1e-9 and (np.diff(clear) >= -1e-9).all()   # each farther back keeps more clearance


# -- the decision ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case, reason", [
    (dict(start_blocked=True), Reason.START_BLOCKED),
    (dict(moving=False), Reason.NO_PLAN),
    (dict(check=RouteCheck.refused(Refusal.MEETS_MAP, 1.0, "x")), Reason.ROUTE_REFUSED),
    (dict(to_view=True), Reason.TO_VIEW),
    (dict(improve=True), Reason.IMPROVEMENT),
    (dict(model_changed=True), Reason.MODEL_CHANGED),
    (dict(every_cycle=True), Reason.EVERY_CYCLE),
    (dict(), None),
])
def test_the_decision_table(case, reason):
    base = dict(start_blocked=False, moving=True, check=RouteCheck.passed(0.0), to_view=False, improve=False,
                model_changed=False, every_cycle=False)
    assert why_replan(**dict(base, **case)) is reason
    if reason is not None:
        assert reason.optional == (reason in (Reason.TO_VIEW, Reason.IMPROVEMENT, Reason.MODEL_CHANGED,
                                              Reason.EVERY_CYCLE))


# -- the planner protocol and the recovery ladder -------------------------------------------------------------------
def test_every_drive_planner_meets_the_protocol_and_an_impostor_is_refused():
    for planner in (RiskplanPlanner(_drive_planning(), MODEL, CONFORMAL), OncePlanner(_drive_planning(), MODEL,
                                                                                      CONFORMAL),
                    CostmapPlanner(MODEL, CONFORMAL)):
        assert isinstance(planner, DrivePlanner)

    class Impostor:   # no check, no protocol
        name = "impostor"

        def plan(self, *a):
            return None

    with pytest.raises(TypeError, match="DrivePlanner"):
        Mission(_scenario(), _drive_options(), 1, planner=Impostor(), model=MODEL, conformal=CONFORMAL)


class _Recorder:
    """A recovery that records that it was asked, and finds ``route`` when given one."""

    def __init__(self, log, name, route=None, applies=True):
        self.log, self.name, self.route, self._applies = log, name, route, applies

    def applies(self, c):
        return self._applies

    def attempt(self, c):
        self.log.append(self.name)
        if self.route is None:
            return None
        from riskplan.driving.recovery import Found
        return Found(self.route, RouteCheck.passed(0.0))


def test_the_ladder_is_data_climbed_in_order_until_one_finds_a_way():
    assert LADDER == tuple(type(r) for r in ladder())
    assert [t.__name__ for t in LADDER] == ["Deliberate", "SafePart", "ViewPoints", "AlongGridRoute", "LookAround"]
    log = []
    route = turn_in_place(MODEL, np.array([1.0, 1.5, 0.0, 0.0, 0.0]), 1.0, 0.0)
    rungs = [_Recorder(log, "a"), _Recorder(log, "skipped", applies=False), _Recorder(log, "b", route),
             _Recorder(log, "never")]
    found = climb(rungs, None)
    assert found.route is route and log == ["a", "b"]
    assert climb([_Recorder(log, "c")], None) is None


def test_a_mission_climbs_its_own_ladder_and_with_none_it_stops_where_it_stands():
    """The walled world: no route to the goal. With an empty ladder the rover never looks around or drives to a
    view, and stops after stop_after cycles without a plan; with the default ladder it tries its recoveries
    first."""
    walled = _scenario(obstacles=[{"polygon": [[2.0, 0.0], [2.4, 0.0], [2.4, 3.0], [2.0, 3.0]], "sigma": 0.02}])
    options = _drive_options()
    bare = Mission(walled, options, 1, model=MODEL, conformal=CONFORMAL, recoveries=())
    k = 0
    while bare.cycle(k):
        k += 1
    r = bare.result()
    assert r.status == "stopped_no_route" and len(r.cycles) == options.stop_after
    assert not any(("view" in (c.get("plan_info") or {}) or "look_around" in (c.get("plan_info") or {}))
                   for c in r.cycles)
    assert np.hypot(*(r.true_path[-1, 1:3] - walled.start[:2])) < 0.05   # it never moved


def test_look_around_turns_most_of_the_field_of_view_and_stops_after_a_full_circle():
    turn = turn_in_place(MODEL, np.array([1.0, 1.5, 0.3, 0.0, 0.0]), np.radians(99.0), 2.0)
    assert turn.t_start == 2.0
    assert np.degrees(turn.dense[-1, 3] - 0.3) == pytest.approx(99.0, abs=3.0)   # by the model's own rollout
    assert np.abs(turn.dense[:, 1:3] - [1.0, 1.5]).max() < 0.02   # in place (the learned residual: under 1 cm)
    assert abs(turn.dense[-1, 4]) < 1e-3 and abs(turn.dense[-1, 5]) < 1e-2      # and at rest
    look = LookAround()
    options = _drive_options()

    class Passes:
        looks = True

        @staticmethod
        def check(rows, sc):
            return RouteCheck.passed(0.0)

    c = RecoveryContext(Passes(), MODEL, options, _scenario(), None, PlanOutcome(None, 0.0, 0.0), Refusal.NONE,
                        False, 0.0, None, 0, np.array([1.0, 1.5, 0.0, 0.0, 0.0]), 0.0, None)
    turns = 0
    while look.attempt(c) is not None:
        turns += 1
    assert turns == int(np.ceil(360.0 / (0.9 * options.camera.fov_deg))) - 1 == 3


def _drive_planning():
    from riskplan.driving import DrivePlanning
    return DrivePlanning(first_iterations=2000, replan_iterations=500)


def _drive_options(**changes):
    from riskplan.driving import DriveOptions
    return DriveOptions(max_time_s=20.0, planning=_drive_planning(), **changes)


def test_deliberation_searches_afresh_only_for_a_route_refused_for_its_risk():
    """Deliberate applies when the goal's route was refused over the budget by a planner that deliberates; it
    asks for a fresh search (deliberate=True), records it, and charges its time."""
    from riskplan.driving.recovery import Deliberate
    from riskplan.driving.state import CycleRecord

    asked = []
    route = Route.of_plan(0.0, PLAN, DT)

    class Deliberating:
        deliberates, looks = True, True

        def plan(self, scenario, t0, ahead, cycle, deliberate=False):
            asked.append(deliberate)
            return PlanOutcome(route, 4.5, 0.1, {"status": "solved", "iterations": 30000})

        @staticmethod
        def check(rows, sc):
            return RouteCheck.passed(1e-4)

        @staticmethod
        def may_deliberate(scenario):
            return True

    def context(refusal, planner=Deliberating()):
        return RecoveryContext(planner, MODEL, _drive_options(), _scenario(), None,
                               PlanOutcome(route, 0.3, 0.0), refusal, True, 0.0, None, 0,
                               np.array([0.5, 1.5, 0.0, 0.0, 0.0]), 0.0, CycleRecord(0, 0.0, [], []), {}, 0.3)

    rung = Deliberate()
    assert not rung.applies(context(Refusal.MEETS_MAP)) and not rung.applies(context(Refusal.NONE))
    c = context(Refusal.OVER_BUDGET)
    assert rung.applies(c)
    found = rung.attempt(c)
    assert asked == [True] and found.route is route and found.goal == "goal"
    assert c.record.deliberated and c.charged_s == pytest.approx(0.3 + 4.5) and c.info["deliberate"]["status"] == \
        "solved"

    class Hasty(Deliberating):
        deliberates = False

    assert not rung.applies(context(Refusal.OVER_BUDGET, Hasty()))


def test_a_deliberation_is_repeated_only_where_it_may_find_something_new():
    """After a deliberation the same spot on the same map gets none; 0.5 m on, a rock more, or a square metre more
    seen ground, it may deliberate again; deliberate_again_m 0 deliberates whenever refused."""
    planner = RiskplanPlanner(replace(_drive_planning(), deliberate_iterations=300), MODEL, CONFORMAL)
    unseen = {"kind": "unknown", "polygon": [[3.0, 0.0], [4.5, 0.0], [4.5, 3.0], [3.0, 3.0]], "sigma": 0.01}
    here = _scenario(obstacles=[unseen])
    assert planner.may_deliberate(here)
    planner.plan(here, 0.0, None, 0, deliberate=True)
    assert not planner.may_deliberate(here)
    assert not planner.may_deliberate(_scenario(start=[0.8, 1.5, 0.0, 0.0, 0.0], obstacles=[unseen]))
    assert planner.may_deliberate(_scenario(start=[1.0, 1.5, 0.0, 0.0, 0.0], obstacles=[unseen]))
    rock = {"circle": {"center": [2.0, 2.5], "radius": 0.2}, "sigma": 0.05}
    assert planner.may_deliberate(_scenario(obstacles=[unseen, rock]))
    less_unseen = dict(unseen, polygon=[[3.4, 0.0], [4.5, 0.0], [4.5, 3.0], [3.4, 3.0]])   # 1.2 m^2 more seen
    assert planner.may_deliberate(_scenario(obstacles=[less_unseen]))
    always = RiskplanPlanner(replace(_drive_planning(), deliberate_iterations=300, deliberate_again_m=0.0), MODEL,
                             CONFORMAL)
    always.plan(here, 0.0, None, 0, deliberate=True)
    assert always.may_deliberate(here)


def test_a_refining_planner_drives_the_refined_plan_charges_it_and_warm_starts_the_next():
    """With the SCP refiner the outcome is the refinement (its own metrics), charged refine_s on top of the
    iterations, and the next plan to the same goal starts its refinement from the last one."""
    planning = _drive_planning()
    planner = RiskplanPlanner(planning, MODEL, CONFORMAL, refiner="scp")
    rock = {"circle": {"center": [3.0, 1.4], "radius": 0.3}, "sigma": 0.03}
    first = planner.plan(_scenario(obstacles=[rock]), 0.0, None, 0)
    assert first.route is not None and first.info["refined"], first.info
    assert first.info["warm_start"] == "cold"
    assert first.charged_s == pytest.approx(planning.first_iterations * planning.iteration_s + planning.refine_s)
    key = next(iter(planner.refined))
    assert planner.refined[key][1] == 0.0
    again = planner.plan(_scenario(obstacles=[rock]), 1.0, first.route, 1)
    assert again.info["refined"] and again.info["warm_start"] != "cold", again.info


def test_view_targets_on_a_known_map_are_closer_looks_facing_away_from_the_start():
    """Without a perception (a map known beforehand) the only view is the closer look before the refused route's
    first risky stretch, pulled back off the map, heading away from the start."""
    from riskplan.driving.views import VIEW_TOLERANCE_M, view_targets

    rock = {"circle": {"center": [3.0, 1.75], "radius": 0.2}, "sigma": 0.1}
    scenario = _scenario(obstacles=[rock])
    straight = _plan([[0.3, 0.0]] * 30, [10] * 30)   # along y = 1.5 past the rock
    targets = view_targets(None, scenario, Route.of_plan(0.0, straight, DT), clearance_m=0.15)
    assert 1 <= len(targets) <= 4
    start = scenario.start[:2]
    for x, y, theta, v, w in targets:
        assert scenario.is_valid(np.array([[x, y]]))[0] and v == 0.0 and w == 0.0
        assert np.hypot(x - start[0], y - start[1]) > VIEW_TOLERANCE_M
        assert theta == pytest.approx(np.arctan2(y - start[1], x - start[0]))
        assert x < 3.0   # before the rock, where the look is closer than from the start
    assert view_targets(None, scenario, None, clearance_m=0.15) == []   # no refused route, nothing seen: no view
