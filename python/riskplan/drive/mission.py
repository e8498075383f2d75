"""A simulated mission: perceive, plan, drive and replan in one loop, in one world drawn from a scenario.

    result = riskplan.drive(riskplan.load_scenario("paper"), seed=1)
    result.status     # "reached", "stopped_no_route", "stopped_budget", "collided", "timeout" or "interrupted"
    result.summary    # collisions, replans, time_to_goal_s, distance_m, replan latency p50/p99, waits, flips

The world is one draw of the scenario's uncertain boundaries (riskplan.evaluation.worlds, seeded); the rover
knows only the workspace, start and goal (or, with ``prior``, the scenario's obstacles as a coarse orbital
map) and perceives the rest. Each cycle of ``cycle_s`` simulated seconds:

1. **capture** from the true pose with the mast camera (riskplan.drive.sensing), placed by the believed pose;
2. **perceive** every capture so far, with the space no capture saw as obstacles;
3. **check** the route ahead on that map (riskplan.drive.planners.check_route): in the free space, and its
   predicted collision probability within the risk budget;
4. **replan** when the check fails, when no route leads to the goal (then to the next best view,
   riskplan.perception.next_view, where the seen space ends), or, with ``improve_every``, to try a better
   route, which replaces one that passes its check only when cheaper by ``flip_margin``. A plan starts at the
   end of the committed prefix (``commit_s`` ahead), so the rover keeps driving while the planner thinks; the
   simulated clock charges the plan its documented time, and a plan that comes after the rover reached the
   end of its committed prefix makes it wait;
5. **drive** ``cycle_s`` of the route on the ground-truth plant with the tracking controller on the believed
   pose (riskplan.drive.rover), checking every step against the true world.

The committed prefix always ends where the rover can stop: the nominal braking path from its end state is in
the free space of the map (the prefix is cut back to the last such point). A route ahead that meets the map
inside the committed prefix is cut at the rover's position: it brakes now. With no plan for ``stop_after``
cycles in a row the rover stands: ``stopped_no_route`` (or ``stopped_budget`` when every plan found was over
the risk budget). ``collided`` is reported if the true rover disc meets the world, which the design must
never let happen. Deterministic for a seed: every random draw is seeded, planning is budgeted in iterations,
and the clock is simulated (the measured latencies are reported beside it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from riskplan.drive.adaptive import OnlineConformal
from riskplan.drive.options import DriveOptions
from riskplan.drive.planners import RiskplanPlanner
from riskplan.drive.route import Route
from riskplan.drive.rover import Rover, braking_path
from riskplan.drive.sensing import capture, clear_of, perceived_map, stabilised
from riskplan.drive.views import VIEW_TOLERANCE_M, safe_prefix, view_targets
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics.simulator import terrain as terrain_named
from riskplan.evaluation.worlds import draw_displacements, realized_world
from riskplan.perception import PerceptionOptions
from riskplan.perception.uncertainty import SigmaRule
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.scenario.model import Scenario

_OPTIONAL_REASONS = ("every cycle", "improvement", "the route leads to a view, not the goal",
                     "the disturbance set changed")

STATUSES = ("reached", "stopped_no_route", "stopped_budget", "stopped_terrain", "collided", "timeout", "interrupted")


@dataclass(frozen=True)
class DriveResult:
    """One mission. status (STATUSES); world (the drawn world, a scenario document); true_path (T, 6) [t, x, y,
    theta, v_x, omega] on the plant at the controller's rate (s, m, rad, m/s, rad/s); believed_path (T, 6) the
    state the rover believed it was in, likewise; cycles (per cycle records, see :func:`drive`); plans
    (every route adopted: {"t", "goal" ("goal" or "view"), "dense" (N, 6)}); captures (riskplan.drive.sensing
    .Capture, in order); maps (the scenario document each cycle planned on); summary; options (as dict); seed;
    planner (its name)."""

    status: str
    world: dict
    true_path: np.ndarray
    believed_path: np.ndarray
    cycles: tuple
    plans: tuple
    captures: tuple = field(repr=False)
    maps: tuple = field(repr=False)
    summary: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict, repr=False)
    seed: int = 0
    planner: str = "riskplan"

    @property
    def final_map(self) -> dict:
        return self.maps[-1] if self.maps else {}


def _percentile(values, q) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


def _side(path_xy: np.ndarray, point: np.ndarray) -> float:
    """+1 / -1: the side of the path (left / right) the point lies on at the path's closest approach."""
    d = np.hypot(*(path_xy - point).T)
    i = int(np.argmin(d))
    j = min(i + 1, len(path_xy) - 1)
    i = j - 1 if j == i else i
    tangent = path_xy[j] - path_xy[i]
    rel = point - path_xy[i]
    return float(np.sign(tangent[0] * rel[1] - tangent[1] * rel[0]))


def path_flip(old_xy: np.ndarray, new_xy: np.ndarray, obstacles, within_m: float = 1.0) -> bool:
    """Whether the new route passes some obstacle (its centre) on the other side than the old one did, among
    the obstacles both pass within ``within_m`` (m)."""
    from riskplan.scenario.model import CircleObstacle

    if len(old_xy) < 2 or len(new_xy) < 2:
        return False
    for o in obstacles:
        c = np.asarray(o.center if isinstance(o, CircleObstacle) else np.mean(o.vertices, axis=0), dtype=float)
        if min(np.hypot(*(old_xy - c).T).min(), np.hypot(*(new_xy - c).T).min()) > within_m:
            continue
        if _side(old_xy, c) * _side(new_xy, c) < 0:
            return True
    return False


class _Mission:
    """The loop's state (see :func:`drive`)."""

    def __init__(self, scenario: Scenario, options: DriveOptions, seed: int, planner, model, conformal, on_cycle):
        self.o, self.seed = options, int(seed)
        self.base = scenario
        self.world = realized_world(scenario, draw_displacements(scenario, seed))
        self.world_doc = self.world.to_dict()
        self.model = model if model is not None else load_model()
        self.conformal = conformal if conformal is not None else load_conformal()
        self.planner = planner if planner is not None else RiskplanPlanner(options.planning, self.model,
                                                                           self.conformal)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, 7]))
        plant = terrain_named(options.terrain)
        self.rover = Rover(scenario.start, self.model, DEFAULT_CONTROL, plant, options.drift_per_m, rng,
                           sensor_rng=np.random.default_rng(np.random.SeedSequence([self.seed, 11])))
        self.online = OnlineConformal(self.model, self.conformal, options.adaptive, plant.sample_rate,
                                      plant.meas_pos) \
            if options.adaptive.enabled or options.adaptive.on_shift != "record" else None
        self.planned_with = self.conformal   # the M the planner's trees and checks use
        self.perception = PerceptionOptions(sigma_rule=SigmaRule(drift_per_m=options.drift_per_m))
        self.dt = self.model.rover.dt
        self.on_cycle = on_cycle
        self.captures, self.cycles, self.plans, self.maps = [], [], [], []
        self.true_path = [[0.0, *self.rover.true]]
        self.believed_path = [[0.0, *self.rover.believed]]
        self.route: Route | None = None
        self.route_goal = "goal"
        self.t = 0.0
        self.no_plan = 0
        self.over_budget = False
        self.status = "timeout"
        self.flips = 0
        self.driven_blind = False   # a planner that never replans drives its first route unchecked
        self.look_spot, self.looks_here = None, 0   # where the rover last turned to look around, and how often
        self.shift_recorded = False
        self.terrain_changed = False
        self.stop_reason = ""       # set: the rover comes to rest and the mission ends with this status
        self.model_changed = False

    def _map(self, x_ce):
        """(PerceptionResult or None, scenario document) of the moment, as the options' knowledge says."""
        o = self.o
        if o.knowledge == "world":  # the oracle: the true world, each boundary at the perception's sigma floor
            doc = dict(self.world_doc, obstacles=[dict(ob, sigma=self.perception.sigma_rule.sigma_floor)
                                                  for ob in self.world_doc["obstacles"]])
            return None, self.planner.map_of(doc)
        prior = self.base if o.knowledge == "prior" else None
        older = len(self.captures) - o.keep_recent
        kept = [c for i, c in enumerate(self.captures) if i >= older or (older - 1 - i) % o.keep_every == 0]
        result, doc = perceived_map(kept, self.base, x_ce, [self.rover.believed[:2]], self.perception,
                                    prior, o.prior_sigma_m)
        doc = stabilised(self.planner.map_of(doc), self.maps[-1] if self.maps else None, o.map_tolerance_m,
                         o.sigma_tolerance)
        return result, doc

    # -- one cycle -----------------------------------------------------------------------------------------------
    def cycle(self, k: int) -> bool:
        """One cycle; False when the mission ends."""
        o, rec = self.o, {"cycle": k, "t": round(self.t, 9)}
        rec["true_pose"] = self.rover.true.tolist()
        rec["believed_pose"] = self.rover.believed.tolist()
        latency = {"plan_s": 0.0, "replan_s": 0.0}
        t0 = time.perf_counter()
        if k % o.capture_every == 0 and o.knowledge != "world":
            self.captures.append(capture(self.world, self.rover.true, self.rover.believed, o.camera,
                                         seed=self.seed * 100003 + k, t=self.t))
        latency["capture_s"] = time.perf_counter() - t0
        # where a new plan starts: the end of the committed prefix, or the rover standing
        moving = self.route is not None and self.route.t_end > self.t + 1e-9
        t_ce = self.route.dense[self.route.index(self.t + o.commit_s), 0] if moving else self.t  # on its rows
        x_ce = self.route.state_at(t_ce) if moving else self.rover.believed
        t1 = time.perf_counter()
        if self.driven_blind:  # a planner that never replans looks at nothing new
            result, doc = None, dict(self.maps[-1], start=[float(v) for v in x_ce])
        else:
            result, doc = self._map(x_ce)
        self.maps.append(doc)
        latency["perceive_s"] = time.perf_counter() - t1
        scenario = clear_of(doc, x_ce, self.base.goal)
        rec.update(replanned=False, deliberated=False, reason="", plan_status="kept" if moving else "none",
                   waited=False, flip=False,
                   charged_s=0.0, predicted_collision_probability=None)
        t2 = time.perf_counter()
        check = None
        if moving and scenario is not None and not self.driven_blind:  # the route ahead on this map
            check = self.planner.check(self.route.rows(self.t), scenario)
            rec["predicted_collision_probability"] = check.collision_probability
        latency["check_s"] = time.perf_counter() - t2
        improve = (o.planning.improve_every > 0 and k % o.planning.improve_every == 0 and check is not None
                   and check.ok and self.route_goal == "goal")
        if self.driven_blind or self.stop_reason:
            pass
        elif scenario is None:
            rec["reason"] = "the map puts the plan's start inside an obstacle"
        elif not moving:
            rec["reason"] = "no plan to drive"
        elif not check.ok:
            rec["reason"] = check.reason
        elif self.route_goal != "goal":
            rec["reason"] = "the route leads to a view, not the goal"
        elif improve:
            rec["reason"] = "improvement"
        elif self.model_changed:
            rec["reason"] = "the disturbance set changed"
        elif self.planner.every_cycle:
            rec["reason"] = "every cycle"
        self.model_changed = False
        if rec["reason"] and scenario is not None:
            self._replan(k, scenario, result, t_ce, check, rec, latency)
        if moving and (scenario is None or (check is not None and not check.ok)) and rec["plan_status"] == "kept":
            committed = self.route.rows(self.t, t_ce)
            safe_now = scenario is not None and scenario.is_valid(committed[:, 1:3]).all()
            self._stop_at(t_ce if safe_now else self.t, rec)  # nothing replaces it: stop where it is safe
        if not self.driven_blind:
            self._keep_safe_stop(scenario, rec)
        rec["latency"] = latency
        end = self._drive(rec)
        if end and self.online is not None:
            end = self._adapt(rec)
        self.cycles.append(rec)
        if self.on_cycle is not None:
            self.on_cycle(rec)
        return end

    def _replan(self, k, scenario, result, t_ce, check, rec, latency) -> None:
        o = self.o
        t3 = time.perf_counter()
        moving = rec["plan_status"] == "kept"
        ahead = self.route if moving else None
        outcome = self.planner.plan(scenario, t_ce, ahead, k)
        latency["replan_s"] = outcome.wall_s   # the goal's plan alone (views and deliberation come on top)
        charged, info = outcome.charged_s, _flat(outcome.info)
        new, new_check = self._admissible(outcome, scenario, info)
        goal = "goal"
        # the route ahead still passes its check (an improvement try, a costmap's every-cycle replan, or a drive
        # to a view that may now see the goal): a goal route replaces it, or it stays
        optional = moving and check is not None and check.ok
        refused_for_risk = outcome.route is not None and "budget" in info.get("refused", "")
        if new is None and refused_for_risk and not optional and getattr(self.planner, "deliberates", False):
            # the kept tree's best route is too risky and the rover will stop: search afresh, longer
            again = self.planner.plan(scenario, t_ce, ahead, k, deliberate=True)
            rec["deliberated"] = True
            charged += again.charged_s
            ainfo = _flat(again.info)
            new, new_check = self._admissible(again, scenario, ainfo)
            info["deliberate"] = ainfo
        if new is None and not optional and self.planner.looks and refused_for_risk:
            # the refused route's safe part: closer, then look again
            new = safe_prefix(outcome.route, scenario, self.planner.check, self.model)
            if new is not None:
                new_check = self.planner.check(new.rows(new.t_start), scenario)
                goal = "view"
                info["partial"] = f"the refused route's first {new.length_m():.2f} m, which pass the check"
        if new is None and not optional and self.planner.looks:  # to a place that shows more
            for target in view_targets(result, scenario, outcome.route, o.view_clearance_m):
                vdoc = dict(scenario.to_dict(), goal=target, goal_tolerance={"position": VIEW_TOLERANCE_M})
                vscen = clear_of(vdoc, scenario.start, target)
                if vscen is None:
                    continue
                view = self.planner.plan(vscen, t_ce, ahead, k)
                charged += view.charged_s
                vinfo = _flat(view.info)
                new, new_check = self._admissible(view, vscen, vinfo)
                info["view"] = dict(vinfo, target=[round(v, 3) for v in target[:2]])
                if new is not None:
                    goal = "view"
                    break
        latency["plan_s"] = time.perf_counter() - t3
        rec.update(charged_s=charged, plan_info=info, replanned=True)
        ready = self.t + self.dt * np.ceil(charged / self.dt - 1e-9)  # plans land on the controller's steps
        if new is None and not optional and not moving and self.planner.looks:
            new = self._look_around(scenario)  # a mast camera sees one way: turn where it stands and look again
            if new is not None:
                new_check = self.planner.check(new.rows(new.t_start), scenario)
                goal = "view"
                info["look_around"] = f"turn {self.looks_here} where it stands"
        if new is None:
            if not optional:
                self.no_plan += 1
                self.over_budget = "budget" in (info.get("refused", "") or
                                                (check.reason if check is not None else ""))
            return
        if optional and "improvement" == rec["reason"] and not outcome.info.get("cost", np.inf) < \
                (1 - o.planning.flip_margin) * outcome.info.get("previous_cost", np.inf):
            info["kept_old"] = f"not cheaper by the flip margin ({o.planning.flip_margin:g})"
            return
        if optional and ready > t_ce + 1e-9:  # too late for the route it would replace, which still holds
            info["kept_old"] = "the new plan would be ready after the committed prefix ends"
            return
        self.no_plan = 0
        if not moving:  # the rover stands: the plan is driven once it is ready
            self.route = Route.of_plan(max(ready, self.t), _as_plan(new), self.dt)
            rec["waited"] = charged > 0
        elif ready > t_ce + 1e-9:  # the rover reaches the end of its committed prefix first: it stops and waits
            self._stop_at(t_ce, rec)
            rec["waited"] = True
            return
        else:
            if path_flip(self.route.rows(t_ce)[:, 1:3], new.dense[:, 1:3], scenario.obstacles):
                self.flips += 1
                rec["flip"] = True
            self.route = self.route.splice(t_ce, new)
        self.route_goal = goal
        self.driven_blind = not getattr(self.planner, "replans", True)
        rec["plan_status"] = "replanned" if goal == "goal" else "view"
        rec["predicted_collision_probability"] = new_check.collision_probability
        t_from = t_ce if moving else self.route.t_start
        self.plans.append({"t": float(t_from), "goal": goal, "dense": self.route.rows(t_from)})

    def _adapt(self, rec) -> bool:
        """Take in this cycle's sensor log (riskplan.drive.adaptive); replan with the updated M when it moved; act
        on the detector. False when the mission ends."""
        a = self.o.adaptive
        self.online.add(self.rover.take_log())
        if self.online.shifted and not self.shift_recorded:
            self.shift_recorded = True
            rec["terrain_shift"] = {"t": self.online.shift_t, "cusum": self.online.cusum}
            if a.on_shift == "stop":  # stop where the committed prefix ends (a safe stop), and plan no more
                self.stop_reason = "stopped_terrain"
                if self.route is not None and self.route.t_end > self.t + 1e-9:
                    self._stop_at(float(self.route.dense[self.route.index(self.t + self.o.commit_s), 0]), rec)
        if a.enabled and self.online.changed_since(self.planned_with) > a.replan_change:
            self.planned_with = self.online.current()
            self.conformal = self.planned_with
            if hasattr(self.planner, "conformal"):
                self.planner.conformal = self.planned_with
            if hasattr(self.planner, "trees"):
                self.planner.trees.clear()   # built on the old M: the next plan grows a fresh tree
            rec["model_update"] = {"linear": list(self.planned_with.linear),
                                   "angular": list(self.planned_with.angular),
                                   "sustained": dict(self.planned_with.sustained)}
            self.model_changed = True   # the next cycle replans on the new M (the route ahead stays if none comes)
        return True

    def _at_rest(self) -> bool:
        return abs(self.rover.true[3]) < 0.02 and abs(self.rover.true[4]) < 0.05

    def _look_around(self, scenario):
        """A turn in place by most of the camera's field of view (left first, then on), at most enough turns to
        have looked all round from here; None once done, or with the all-round camera."""
        fov = self.o.camera.fov_deg
        here = np.asarray(self.rover.believed[:2])
        if self.look_spot is None or np.hypot(*(here - self.look_spot)) > VIEW_TOLERANCE_M:
            self.look_spot, self.looks_here = here, 0
        if fov >= 360.0 or self.looks_here >= int(np.ceil(360.0 / (0.9 * fov))) - 1:
            return None
        self.looks_here += 1
        route = turn_in_place(self.model, self.rover.believed, np.radians(0.9 * fov), self.t)
        return route if self.planner.check(route.dense, scenario).ok else None

    def _admissible(self, outcome, scenario, info):
        """(route, RouteCheck) of a planner's outcome when it may be driven, else (None, None) with why in info."""
        if outcome.route is None:
            return None, None
        checked = self.planner.check(outcome.route.rows(outcome.route.t_start), scenario)
        if not checked.ok:
            info["refused"] = checked.reason
            info["collision_probability"] = checked.collision_probability
            return None, None
        return outcome.route, checked

    def _stop_at(self, t: float, rec) -> None:
        if self.route is not None:
            self.route = self.route.truncated(max(t, self.t))
            rec["plan_status"] = "stopping"

    def _keep_safe_stop(self, scenario, rec) -> None:
        """The committed prefix ends where the braking path is clear on the map; cut it back until it does."""
        if self.route is None or scenario is None or self.route.t_end <= self.t + 1e-9:
            rec["commit_end"] = None
            return
        t_ce = self.route.dense[self.route.index(self.t + self.o.commit_s), 0]
        t = t_ce
        while t > self.t + 1e-9:
            stop = braking_path(self.model, self.route.state_at(t))
            if scenario.is_valid(stop[:, :2]).all():
                break
            t -= self.dt
        if t < t_ce - 1e-9:
            self.route = self.route.truncated(max(t, self.t))
            rec["plan_status"] = "stopping"
        rec["commit_end"] = {"t": float(min(max(t, self.t), self.route.t_end)),
                             "state": self.route.state_at(max(t, self.t)).tolist()}

    def _drive(self, rec) -> bool:
        """Drive this cycle; False when the mission ends."""
        o, t_next = self.o, self.t + self.o.cycle_s
        if o.terrain_after and self.t >= o.terrain_change_s - 1e-9 and not self.terrain_changed:
            self.rover.terrain = terrain_named(o.terrain_after)   # the ground changes under the rover
            self.terrain_changed = True
            rec["terrain_change"] = o.terrain_after
        steps = int(round(o.cycle_s / self.dt))
        hit = None
        path = []
        if self.route is None or self.route.t_end <= self.t + 1e-9:
            path, hit = self.rover.hold(steps, self.world)
        else:
            wait = int(round(max(0.0, self.route.t_start - self.t) / self.dt))
            if wait:
                held, hit = self.rover.hold(min(wait, steps), self.world)
                path.append(held)
            rows = self.route.rows(max(self.t, self.route.t_start), t_next)
            moved, h = self.rover.track(rows, self.world)
            hit = hit if hit is not None else (None if h is None else h + wait)
            path.append(moved)
            rest = steps - wait - (len(rows) - 1)
            if rest > 0:  # the route ended inside the cycle: the rover stops there
                held, h = self.rover.hold(rest, self.world)
                hit = hit if hit is not None else (None if h is None else steps - rest + h)
                path.append(held)
            path = np.concatenate([p for p in path if len(p)]) if any(len(p) for p in path) else np.zeros((0, 5))
        times = self.t + self.dt * (1 + np.arange(len(path)))
        self.true_path += [[float(t), *x] for t, x in zip(times, path)]
        self.believed_path += [[float(t), *x] for t, x in zip(times, self.rover.believed_log)]
        self.rover.believed_log.clear()
        self.t = t_next
        if hit is not None:
            self.status = "collided"
            rec["collided_at"] = float(times[hit])
            return False
        ended = self.route is not None and self.route.t_end <= self.t + 1e-9
        if ended and self.route_goal == "goal" and self.base.in_goal(self.rover.believed):
            self.status = "reached"
            return False
        if self.stop_reason and (self.route is None or ended) and self._at_rest():
            self.status = self.stop_reason
            return False
        if self.no_plan >= o.stop_after and (self.route is None or ended):
            self.status = "stopped_budget" if self.over_budget else "stopped_no_route"
            return False
        return self.t < o.max_time_s - 1e-9

    # -- the result ----------------------------------------------------------------------------------------------
    def result(self) -> DriveResult:
        true = np.array(self.true_path)
        moved = float(np.hypot(*np.diff(true[:, 1:3], axis=0).T).sum()) if len(true) > 1 else 0.0
        replans = [c for c in self.cycles if c["replanned"]]
        warm = [c for c in replans if c.get("plan_info", {}).get("warm") and not c["deliberated"]]
        waited = [c for c in self.cycles if c["waited"]]
        # a wait while the route ahead still passed its check (by design none: such a replan comes in time or is
        # dropped); waits on a route the map invalidated, or with none to drive, are counted apart
        valid = [c for c in waited if c["reason"] in _OPTIONAL_REASONS]
        summary = {
            "collisions": int(self.status == "collided"),
            "replans": len(replans),
            "time_to_goal_s": float(self.t) if self.status == "reached" else None,
            "distance_m": moved,
            "goal_error_m": float(np.hypot(*(self.rover.true[:2] - self.base.goal[:2]))),
            # measured on this machine (not part of what a seed determines)
            "replan_latency_s": _latency([c["latency"]["replan_s"] for c in warm]),
            "plan_latency_s": _latency([c["latency"]["plan_s"] for c in replans]),
            "deliberations": int(sum(c["deliberated"] for c in self.cycles)),
            "cycle_latency_s": _latency([sum(c["latency"].values()) for c in self.cycles]),
            # charged to the simulated clock (DrivePlanning.iteration_s, refine_s)
            "charged_latency_s": _latency([c["charged_s"] for c in replans]),
            "waited_cycles": len(waited),
            "waited_cycles_plan_valid": len(valid),
            "path_flips": int(self.flips),
            "path_flips_per_10m": float(10.0 * self.flips / moved) if moved > 0 else 0.0,
            "cycles": len(self.cycles),
            "captures": len(self.captures),
            "terrain": self.o.terrain,
            "terrain_shift_t": self.online.shift_t if self.online is not None else None,
            "coverage_of_M": self.online.coverage() if self.online is not None else None,
            "model_updates": int(sum("model_update" in c for c in self.cycles)),
            "predicted_collision_probability": [c["predicted_collision_probability"] for c in replans
                                                if c["plan_status"] in ("replanned", "view")],
        }
        return DriveResult(self.status, self.world_doc, true, np.array(self.believed_path), tuple(self.cycles),
                           tuple(self.plans), tuple(self.captures), tuple(self.maps), summary, self.o.to_dict(),
                           self.seed, getattr(self.planner, "name", "riskplan"))


def _latency(values) -> dict:
    """p50 and p99 (s) of measured or charged latencies; None for both when there are none."""
    return {"p50": _percentile(values, 50), "p99": _percentile(values, 99), "n": len(values)}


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

    class _Plan:
        pass
    plan = _Plan()
    plan.controls, plan.substeps, plan.dense = np.array(controls), np.ones(len(controls), dtype=int), np.array(rows)
    return Route.of_plan(t0, plan, dt)


def _flat(info: dict) -> dict:
    """A planner's info without its nested reports (drive.json keeps the scalars)."""
    return {k: v for k, v in info.items() if not isinstance(v, dict)}


def _as_plan(route: Route):
    """A route as the plan shape Route.of_plan reads (controls, substeps, dense)."""
    class _Plan:
        controls = np.array([e.u for e in route.edges]).reshape(-1, 2)
        substeps = np.array([e.n for e in route.edges], dtype=int)
        dense = route.dense
    return _Plan()


def drive(scenario: Scenario, options: DriveOptions | None = None, seed: int = 0, *, planner=None, model=None,
          conformal=None, on_cycle=None, progress: bool = False) -> DriveResult:
    """One simulated mission on ``scenario`` (see the module docstring): a world drawn with ``seed``, the rover
    driving from its start to its goal. ``planner``: a drive planner (riskplan.drive.planners; default
    riskplan's); ``on_cycle(record)`` after every cycle; ``progress``: a bar per cycle on a terminal. Ctrl-C
    ends the mission with status "interrupted" and the cycles so far."""
    options = options if options is not None else DriveOptions()
    m = _Mission(scenario, options, seed, planner, model, conformal, on_cycle)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=int(np.ceil(options.max_time_s / options.cycle_s)), desc="drive", unit="cycle",
                   leave=False, disable=None)
    try:
        k = 0
        while m.cycle(k):
            k += 1
            if bar is not None:
                bar.update(1)
                bar.set_postfix(t=f"{m.t:.0f}s", replans=sum(c["replanned"] for c in m.cycles))
    except KeyboardInterrupt:
        m.status = "interrupted"
    finally:
        if bar is not None:
            bar.close()
    return m.result()


__all__ = ["DriveResult", "STATUSES", "drive", "path_flip"]
