"""The recovery ladder: what a drive tries, in order, when its planner's route to the goal may not be driven and
the route ahead no longer holds, before a cycle counts as one without a plan (nav2's recoveries, as data).

========================  ====================================================================================
recovery                  what it tries
========================  ====================================================================================
:class:`Deliberate`       the route was refused for its risk and the planner deliberates: a fresh, longer
                          search (DrivePlanning.deliberate_iterations), where it may find something new
                          (DrivePlanning.deliberate_again_m: moved, or the map changed)
:class:`SafePart`         the route was refused for its risk: drive its longest prefix that passes the check on
                          its own, then look again (riskplan.driving.views.safe_prefix)
:class:`ViewPoints`       plan to a place that shows more: a closer look, before the route skims unknown space,
                          where the optimistic route leaves the seen space (riskplan.driving.views.view_targets)
:class:`AlongGridRoute`   a grid route to the goal through seen-free and unknown space exists
                          (riskplan.planning.grid_route): plan to its points 1-3 m ahead in seen-free space, the
                          guidance a narrow passage needs that random extensions rarely thread
:class:`LookAround`       standing still: turn in place by most of the camera's field of view, and look again
========================  ====================================================================================

A drive stops with ``stopped_no_route`` only at a real dead end: the ladder found nothing for ``stop_after``
cycles and :func:`dead_end` finds no grid route to the goal through seen-free and unknown space (the record's
``dead_end`` says why). Otherwise it goes on trying until its time limit.

Each is an object with ``applies(context)`` and ``attempt(context)``, which returns a :class:`Found` route or None;
the first that finds one ends the ladder. Adding a recovery is adding an entry to :data:`LADDER` (or passing a
ladder of one's own to riskplan.driving.loop.Mission). Units: metres, seconds, radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from riskplan.driving.interface import Refusal
from riskplan.driving.route import Route
from riskplan.driving.sensing import clear_of
from riskplan.driving.views import VIEW_TOLERANCE_M, safe_prefix, view_targets
from riskplan.planning.grid_route import PLANNER_MARGIN_M, grid_route
from riskplan.planning.trajectory import Trajectory


@dataclass(frozen=True)
class Found:
    """A route a recovery found: the route (from the plan's start), its RouteCheck, and where it leads ("goal" or
    "view")."""

    route: Route
    check: object
    goal: str = "view"


@dataclass
class RecoveryContext:
    """What a recovery sees: the mission's planner and model, the drive's options, the map of the moment
    (``scenario``) and its perception (``perception``, None for a map known beforehand), the goal's outcome and
    its check (``outcome``, ``refusal``), whether the rover moves, where the plan starts (``t_ce``), the route
    ahead (``ahead``), the cycle, the believed pose and time, the plan's info (recoveries add their own) and the
    simulated time charged so far (recoveries add theirs)."""

    planner: object
    model: object
    options: object
    scenario: object
    perception: object
    outcome: object
    refusal: Refusal
    moving: bool
    t_ce: float
    ahead: object
    cycle: int
    believed: np.ndarray
    t: float
    record: object
    info: dict = field(default_factory=dict)
    charged_s: float = 0.0

    @property
    def refused_for_risk(self) -> bool:
        """The goal's route was found and refused for its risk alone."""
        return self.outcome.route is not None and self.refusal is Refusal.OVER_BUDGET

    def admissible(self, outcome, scenario, info: dict):
        """(route, RouteCheck) of a planner's outcome when it may be driven on ``scenario``, else (None, its
        check or None), with why in ``info``."""
        if outcome.route is None:
            return None, None
        checked = self.planner.check(outcome.route.rows(outcome.route.t_start), scenario)
        if not checked.ok:
            info["refused"] = checked.reason
            info["collision_probability"] = checked.collision_probability
            return None, checked
        return outcome.route, checked


    def plan_to(self, target, key: str, **noted) -> "Found | None":
        """Plan from the plan's start to ``target`` (5,) as a view (within VIEW_TOLERANCE_M); the Found route when
        it may be driven, else None. What the plan did goes in ``info[key]`` (with ``noted``), its time is
        charged."""
        doc = dict(self.scenario.to_dict(), goal=target, goal_tolerance={"position": VIEW_TOLERANCE_M})
        scenario = clear_of(doc, self.scenario.start, target)
        if scenario is None:
            return None
        view = self.planner.plan(scenario, self.t_ce, self.ahead, self.cycle)
        self.charged_s += view.charged_s
        info = flat(view.info)
        route, check = self.admissible(view, scenario, info)
        self.info[key] = dict(info, target=[round(v, 3) for v in target[:2]], **noted)
        return Found(route, check) if route is not None else None


def flat(info: dict) -> dict:
    """A planner's info without its nested reports (drive.json keeps the scalars)."""
    return {k: v for k, v in info.items() if not isinstance(v, dict)}


class Deliberate:
    """The kept tree's best route is too risky and the rover will stop: search afresh, longer."""

    def applies(self, c: RecoveryContext) -> bool:
        return c.refused_for_risk and c.planner.deliberates and c.planner.may_deliberate(c.scenario)

    def attempt(self, c: RecoveryContext) -> Found | None:
        again = c.planner.plan(c.scenario, c.t_ce, c.ahead, c.cycle, deliberate=True)
        c.record.deliberated = True
        c.charged_s += again.charged_s
        info = flat(again.info)
        route, check = c.admissible(again, c.scenario, info)
        c.info["deliberate"] = info
        return Found(route, check, "goal") if route is not None else None


class SafePart:
    """The refused route's safe part: closer, then look again."""

    def applies(self, c: RecoveryContext) -> bool:
        return c.planner.looks and c.refused_for_risk

    def attempt(self, c: RecoveryContext) -> Found | None:
        part = safe_prefix(c.outcome.route, c.scenario, c.planner.check, c.model)
        if part is None:
            return None
        c.info["partial"] = f"the refused route's first {part.length_m():.2f} m, which pass the check"
        return Found(part, c.planner.check(part.rows(part.t_start), c.scenario))


class ViewPoints:
    """Plan to a place that shows more (riskplan.driving.views.view_targets, in their order)."""

    def applies(self, c: RecoveryContext) -> bool:
        return c.planner.looks

    def attempt(self, c: RecoveryContext) -> Found | None:
        for target in view_targets(c.perception, c.scenario, c.outcome.route, c.options.view_clearance_m):
            found = c.plan_to(target, "view")
            if found is not None:
                return found
        return None


class AlongGridRoute:
    """Guidance: a grid route to the goal on the map, unseen space passable (riskplan.planning.grid_route); plan
    to its points ``GRID_STEPS_M`` ahead whose rover disc keeps ``view_clearance_m`` in seen-free space, nearest
    the goal first."""

    def applies(self, c: RecoveryContext) -> bool:
        return c.planner.looks

    def attempt(self, c: RecoveryContext) -> Found | None:
        scenario = c.scenario
        guide = grid_route(scenario, clearance_m=GUIDE_CLEARANCE_M, unknown="free")
        if not guide.found:
            c.info["grid_route"] = guide.why
            return None
        along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(guide.path, axis=0).T))]
        clear = scenario.sdf(guide.path) if len(scenario.obstacles) else np.full(len(guide.path), np.inf)
        for step in sorted(GRID_STEPS_M, reverse=True):
            k = int(np.searchsorted(along, min(step, along[-1])))
            k = min(k, len(guide.path) - 1)
            while k > 0 and clear[k] < c.options.view_clearance_m:  # back to where it is seen and clear
                k -= 1
            if along[k] < VIEW_TOLERANCE_M:
                continue
            ahead = guide.path[min(k + 3, len(guide.path) - 1)] - guide.path[k]
            target = [float(guide.path[k, 0]), float(guide.path[k, 1]), float(np.arctan2(ahead[1], ahead[0])), 0.0,
                      0.0]
            found = c.plan_to(target, "grid_route", ahead_m=round(float(along[k]), 2))
            if found is not None:
                return found
        return None


#: the clearance (m) the guiding grid route keeps: AO-RRT's hard margin, so that it finds the passages the planner
#: may take
GUIDE_CLEARANCE_M = PLANNER_MARGIN_M

#: how far along the grid route (m) AlongGridRoute places its targets: about a next-best-view step and two more
GRID_STEPS_M = (1.0, 2.0, 3.0)


def dead_end(scenario) -> str:
    """Why the rover is at a real dead end on ``scenario`` (the map of the moment, its start the rover's): no grid
    route to the goal through seen-free and unknown space (riskplan.planning.grid_route) that keeps AO-RRT's hard
    margin (GUIDE_CLEARANCE_M), so none the planner may take; "" when a route exists."""
    route = grid_route(scenario, clearance_m=GUIDE_CLEARANCE_M, unknown="free")
    return "" if route.found else route.why


class LookAround:
    """A mast camera sees one way: standing still, turn where it stands and look again. A turn is most of the
    camera's field of view (left first, then on), at most enough turns to have looked all round from one spot;
    none with the all-round camera."""

    def __init__(self):
        self.spot, self.turns = None, 0   # where the rover last turned to look around, and how often

    def applies(self, c: RecoveryContext) -> bool:
        return not c.moving and c.planner.looks

    def attempt(self, c: RecoveryContext) -> Found | None:
        fov = c.options.camera.fov_deg
        here = np.asarray(c.believed[:2])
        if self.spot is None or np.hypot(*(here - self.spot)) > VIEW_TOLERANCE_M:
            self.spot, self.turns = here, 0
        if fov >= 360.0 or self.turns >= int(np.ceil(360.0 / (0.9 * fov))) - 1:
            return None
        self.turns += 1
        route = turn_in_place(c.model, c.believed, np.radians(0.9 * fov), c.t)
        if not c.planner.check(route.dense, c.scenario).ok:
            return None
        c.info["look_around"] = f"turn {self.turns} where it stands"
        return Found(route, c.planner.check(route.rows(route.t_start), c.scenario))


def ladder() -> tuple:
    """A fresh recovery ladder in its order (module docstring); recoveries may keep state across cycles."""
    return (Deliberate(), SafePart(), ViewPoints(), AlongGridRoute(), LookAround())


#: the ladder's recoveries in order (each mission makes its own with :func:`ladder`)
LADDER = tuple(type(r) for r in ladder())


def climb(recoveries, context: RecoveryContext) -> Found | None:
    """The first route a recovery of ``recoveries`` finds, in order, among those that apply; None when none does."""
    for recovery in recoveries:
        if recovery.applies(context):
            found = recovery.attempt(context)
            if found is not None:
                return found
    return None


def turn_in_place(model, state, angle_rad: float, t0: float, omega_cmd: float | None = None) -> Route:
    """A route that turns the rover where it stands by about ``angle_rad`` (left for > 0) at ``omega_cmd``
    (rad/s; default the rover's largest), then stops: held commands (0, omega) one model step each until the
    nominal heading has turned far enough, then (0, 0) for a second."""
    dt = model.rover.dt
    omega_cmd = model.rover.omega_cmd_max if omega_cmd is None else omega_cmd
    rover = model.rover_model()
    x = np.array(state, dtype=float)
    x[3:] = 0.0
    start, rows, controls = x[2], [np.r_[0.0, x]], []
    omega = float(np.sign(angle_rad) or 1.0) * omega_cmd
    while abs(x[2] - start) < abs(angle_rad) - abs(x[4]) * model.rover.tau_omega and len(controls) < 10000:
        u = np.array([0.0, omega])
        x = np.asarray(rover.rollout(x, u, 1, np.zeros(2)))[-1]
        controls.append(u)
        rows.append(np.r_[len(controls) * dt, x])
    for _ in range(int(round(1.0 / dt))):
        x = np.asarray(rover.rollout(x, np.zeros(2), 1, np.zeros(2)))[-1]
        controls.append(np.zeros(2))
        rows.append(np.r_[len(controls) * dt, x])
    plan = Trajectory.of_controls(np.array(rows), np.array(controls), np.ones(len(controls), dtype=int), dt)
    return Route.of_plan(t0, plan, dt)


__all__ = ["AlongGridRoute", "Deliberate", "Found", "GRID_STEPS_M", "GUIDE_CLEARANCE_M", "LADDER", "LookAround",
           "RecoveryContext", "SafePart", "ViewPoints", "climb", "dead_end", "flat", "ladder", "turn_in_place"]
