"""A simulated mission: perceive, plan, drive and replan in one loop, in one world drawn from a scenario.

    result = riskplan.drive(riskplan.load_scenario("paper"), seed=1)
    result.status     # one of riskplan.driving.STATUSES: "reached", "stopped_no_route", "stopped_budget",
                      # "stopped_terrain", "collided", "timeout" or "interrupted"
    result.summary    # collisions, replans, time_to_goal_s, distance_m, replan latency p50/p99, waits, flips

The world is one draw of the scenario's uncertain boundaries (riskplan.evaluation.worlds, seeded); the rover
knows only the workspace, start and goal (or, with ``prior``, the scenario's obstacles as a coarse orbital
map) and perceives the rest. Each cycle of ``cycle_s`` simulated seconds (:meth:`Mission.cycle`):

1. **capture** from the true pose with the mast camera (riskplan.driving.sensing), placed by the believed pose;
2. **perceive** every capture so far, with the space no capture saw as obstacles;
3. **check** the route ahead on that map (the planner's check, riskplan.driving.interface.RouteCheck): in the
   free space, and its predicted collision probability within the risk budget;
4. **decide** whether to replan (riskplan.driving.decision): when the check fails, when no route leads to the
   goal, or, with ``improve_every``, to try a better route, which replaces one that passes its check only when
   cheaper by ``flip_margin``;
5. **replan** from the end of the committed prefix (``commit_s`` ahead, riskplan.driving.commitment), so the
   rover keeps driving while the planner thinks; when the goal's route may not be driven, the recovery ladder
   (riskplan.driving.recovery: deliberate, the safe part, view points, a look around) runs before the cycle
   counts as one without a plan. The simulated clock charges the plan its documented time, and a plan that
   comes after the rover reached the end of its committed prefix makes it wait;
6. **commit**: the committed prefix always ends at point R, where the rover can stop (riskplan.driving
   .commitment: the prefix and its braking path in seen-free space, for the nominal rover and the tracked ensemble
   under M); the route beyond may cross unseen space (riskplan.driving.optimism), which a later cycle sees;
7. **drive** ``cycle_s`` of the route on the ground-truth plant with the tracking controller on the believed
   pose (riskplan.driving.rover), checking every step against the true world;
8. **adapt** M to the rover's own log (riskplan.driving.adaptation).

A route ahead that meets the map inside the committed prefix is cut at the rover's position: it brakes now.
With no plan for ``stop_after`` cycles in a row the rover stands: ``stopped_no_route`` (or ``stopped_budget``
when every plan found was over the risk budget). ``collided`` is reported if the true rover disc meets the world,
which the design must never let happen. Deterministic for a seed: every random draw is seeded, planning is
budgeted in iterations, and the clock is simulated (the measured latencies are reported beside it).
"""

from __future__ import annotations

import time

import numpy as np

from riskplan.driving.adaptation import Adaptation
from riskplan.driving.commitment import keep_safe_stop, plan_start, stop_at
from riskplan.driving.decision import Reason, why_replan
from riskplan.driving.flips import path_flip
from riskplan.driving.interface import DrivePlanner, Refusal
from riskplan.driving.options import DriveOptions
from riskplan.driving.planners import RiskplanPlanner
from riskplan.driving.optimism import blocked_prior, rock_cover
from riskplan.driving.recovery import RecoveryContext, climb, dead_end, flat, ladder
from riskplan.driving.result import DriveResult, summarise
from riskplan.driving.rover import Rover
from riskplan.driving.sensing import capture, clear_of, perceived_map, stabilised
from riskplan.driving.state import CycleRecord, DriveSetup, DriveState, Trace
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics.simulator import terrain as terrain_named
from riskplan.evaluation.worlds import draw_displacements, realized_world
from riskplan.perception import PerceptionOptions
from riskplan.perception.uncertainty import SigmaRule
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.scenario.loader import scenario_from_dict
from riskplan.scenario.model import Scenario


class Mission:
    """One mission's loop (module docstring): ``cycle(k)`` runs cycle k, ``result()`` gives the DriveResult.
    ``planner``: a DrivePlanner (default riskplan's); ``recoveries``: the recovery ladder (default
    riskplan.driving.recovery.ladder()); ``on_cycle(record)`` after every cycle, with the cycle's drive.json row."""

    def __init__(self, scenario: Scenario, options: DriveOptions, seed: int, planner=None, model=None,
                 conformal=None, on_cycle=None, recoveries=None):
        model = model if model is not None else load_model()
        conformal = conformal if conformal is not None else load_conformal()
        planner = planner if planner is not None else RiskplanPlanner(options.planning, model, conformal)
        if not isinstance(planner, DrivePlanner):
            raise TypeError(f"planner: {type(planner).__name__} is not a riskplan.driving.interface.DrivePlanner")
        seed = int(seed)
        world = realized_world(scenario, draw_displacements(scenario, seed))
        self.setup = DriveSetup(options, seed, scenario, world.to_dict(), model, planner,
                                PerceptionOptions(sigma_rule=SigmaRule(drift_per_m=options.drift_per_m)),
                                model.rover.dt)
        plant = terrain_named(options.terrain)
        rover = Rover(scenario.start, model, DEFAULT_CONTROL, plant, options.drift_per_m,
                      np.random.default_rng(np.random.SeedSequence([seed, 7])),
                      sensor_rng=np.random.default_rng(np.random.SeedSequence([seed, 11])))
        self.state = DriveState(world=world, rover=rover)
        self.trace = Trace(true_path=[[0.0, *rover.true]], believed_path=[[0.0, *rover.believed]])
        self.adaptation = Adaptation.of(options.adaptive, model, conformal, plant)
        self.recoveries = tuple(recoveries) if recoveries is not None else ladder()
        self.on_cycle = on_cycle
        self._oracle_doc = None    # the oracle's map, made once (knowledge world)
        self.conformal = conformal  # the calibrated M; the commitment's ensemble uses the one plans are made with

    def set_world(self, world: Scenario) -> None:
        """The true world changes under the rover from now on (a rock rolls in: a test or a what-if)."""
        self.state.world = world

    # -- one cycle, in named steps -------------------------------------------------------------------------------
    def cycle(self, k: int) -> bool:
        """One cycle (module docstring); False when the mission ends."""
        s, o = self.state, self.setup.options
        rec = CycleRecord(k, round(s.t, 9), s.rover.true.tolist(), s.rover.believed.tolist())
        latency = {"plan_s": 0.0, "replan_s": 0.0}
        self._capture(k, latency)
        moving = s.moving
        t_ce, x_ce = plan_start(s, o.commit_s)
        perception, scenario = self._perceive(x_ce, latency)
        rec.plan_status = "kept" if moving else "none"
        check = self._check(moving, scenario, rec, latency)
        rec.set_reason(self._decide(k, moving, scenario, check), check)
        if self.adaptation is not None:
            self.adaptation.model_changed = False
        if rec.reason is not None and scenario is not None:
            self._replan(k, scenario, perception, t_ce, check, rec, latency)
        if moving and (scenario is None or (check is not None and not check.ok)) and rec.plan_status == "kept":
            self._brake(scenario, t_ce, rec)   # nothing replaces the refused route: stop where it is safe
        if not s.driven_blind:
            keep_safe_stop(s, scenario, self.setup.model, o.commit_s, rec,
                           self.adaptation.planned_with if self.adaptation is not None else self.conformal)
        rec.latency = latency
        go_on = self._drive(rec)
        if go_on and self.adaptation is not None:
            self.adaptation.step(s, self.setup.planner, s.rover.take_log(), o.commit_s, rec)
        self.trace.cycles.append(rec)
        if self.on_cycle is not None:
            self.on_cycle(rec.to_dict())
        return go_on

    def _capture(self, k: int, latency: dict) -> None:
        o, s = self.setup.options, self.state
        t0 = time.perf_counter()
        if k % o.capture_every == 0 and o.knowledge != "world":
            self.trace.captures.append(capture(s.world, s.rover.true, s.rover.believed, o.camera,
                                               seed=self.setup.seed * 100003 + k, t=s.t))
        latency["capture_s"] = time.perf_counter() - t0

    def _perceive(self, x_ce, latency: dict):
        """(PerceptionResult or None, the scenario to plan on from x_ce, or None when x_ce is inside the map)."""
        t1 = time.perf_counter()
        if self.state.driven_blind:  # a planner that never replans looks at nothing new
            result, doc = None, dict(self.trace.maps[-1], start=[float(v) for v in x_ce])
        else:
            result, doc = self._map(x_ce)
        self.trace.maps.append(doc)
        latency["perceive_s"] = time.perf_counter() - t1
        return result, clear_of(doc, x_ce, self.setup.base.goal)

    def _map(self, x_ce):
        """(PerceptionResult or None, scenario document) of the moment, as the options' knowledge says."""
        o, planner = self.setup.options, self.setup.planner
        if o.knowledge == "world":
            return None, planner.map_of(self._oracle_map())
        prior = self.setup.base if o.knowledge == "prior" else None
        captures = self.trace.captures
        older = len(captures) - o.keep_recent
        kept = [c for i, c in enumerate(captures) if i >= older or (older - 1 - i) % o.keep_every == 0]
        result, doc = perceived_map(kept, self.setup.base, x_ce, [self.state.rover.believed[:2]],
                                    self.setup.perception, prior, o.prior_sigma_m)
        doc = stabilised(planner.map_of(doc), self.trace.maps[-1] if self.trace.maps else None, o.map_tolerance_m,
                         o.sigma_tolerance)
        return result, doc

    def _oracle_map(self) -> dict:
        """The oracle's map: the true world, each boundary at the perception's sigma floor widened by the
        localisation drift over its distance from the mission's start (the map is in the world's frame, the rover
        in the one it believes: SigmaRule.with_drift, the rule perceived maps use from the plan's start)."""
        if self._oracle_doc is None:
            rule, start = self.setup.perception.sigma_rule, self.setup.base.start
            self._oracle_doc = dict(self.setup.world_doc, obstacles=[
                dict(ob, sigma=rule.with_drift_from(rule.sigma_floor, ob, start))
                for ob in self.setup.world_doc["obstacles"]])
        return self._oracle_doc

    def _check(self, moving: bool, scenario, rec: CycleRecord, latency: dict):
        """The route ahead's RouteCheck on this map (None without a route ahead, a map, or when driving blind)."""
        t2 = time.perf_counter()
        check = None
        if moving and scenario is not None and not self.state.driven_blind:
            check = self.setup.planner.check(self.state.route.rows(self.state.t), scenario)
            rec.predicted_collision_probability = check.collision_probability
            if check.refusal is Refusal.MEETS_MAP and self.state.route_unknown_m > 0:
                self.trace.optimism["optimistic_blocked"] += 1   # its unseen tail turned out rock
                self.state.route_unknown_m = 0.0
        latency["check_s"] = time.perf_counter() - t2
        return check

    def _decide(self, k: int, moving: bool, scenario, check) -> Reason | None:
        s, planning = self.state, self.setup.options.planning
        if s.driven_blind or s.stop_reason:
            return None
        improve = (planning.improve_every > 0 and k % planning.improve_every == 0 and check is not None
                   and check.ok and s.route_goal == "goal")
        short = moving and s.route_goal == "goal" and not self.setup.base.in_goal(s.route.state_at(s.route.t_end))
        return why_replan(start_blocked=scenario is None, moving=moving, check=check,
                          to_view=s.route_goal != "goal", short_of_goal=short, improve=improve,
                          model_changed=self.adaptation is not None and self.adaptation.model_changed,
                          every_cycle=self.setup.planner.every_cycle)

    def _brake(self, scenario, t_ce: float, rec: CycleRecord) -> None:
        """The route ahead was refused and nothing replaced it: stop at the committed end when the prefix up to it
        is clear on the map, else where the rover is."""
        s = self.state
        committed = s.route.rows(s.t, t_ce)
        safe_now = scenario is not None and scenario.is_valid(committed[:, 1:3]).all()
        stop_at(s, t_ce if safe_now else s.t, rec)

    # -- replanning ----------------------------------------------------------------------------------------------
    def _replan(self, k, scenario, perception, t_ce, check, rec: CycleRecord, latency: dict) -> None:
        """Plan to the goal from the committed end; climb the recovery ladder when that route may not be driven
        and the route ahead no longer holds; adopt what was found."""
        s, planner = self.state, self.setup.planner
        t3 = time.perf_counter()
        moving = rec.plan_status == "kept"
        ahead = s.route if moving else None
        outcome = planner.plan(scenario, t_ce, ahead, k)
        latency["replan_s"] = outcome.wall_s   # the goal's plan alone (recoveries come on top)
        info = flat(outcome.info)
        c = RecoveryContext(planner, self.setup.model, self.setup.options, scenario, perception, outcome,
                            Refusal.NONE, moving, t_ce, ahead, k, s.rover.believed, s.t, rec, info,
                            self._thinking_s() + outcome.charged_s)
        new, new_check = c.admissible(outcome, scenario, info)
        if new is None and new_check is not None:
            c.refusal = new_check.refusal
        goal = "goal"
        # the route ahead still passes its check (an improvement try, a costmap's every-cycle replan, or a drive
        # to a view that may now see the goal): a goal route replaces it, or it stays
        optional = moving and check is not None and check.ok
        if new is None and not optional and outcome.route is None:
            # no route at all: at a real dead end no recovery can help (unseen space counts as passable there)
            info["dead_end"] = self._dead_end() or None
        if new is None and not optional and not info.get("dead_end"):
            found = climb(self.recoveries, c)
            if found is not None:
                new, new_check, goal = found.route, found.check, found.goal
        latency["plan_s"] = time.perf_counter() - t3
        rec.charged_s, rec.plan_info, rec.replanned = c.charged_s, info, True
        if new is None:
            if not optional:
                s.no_plan += 1
                # over the budget: the goal's route was refused for its risk, or (none refused) the route ahead was
                refused = c.refusal if c.refusal is not Refusal.NONE else (check.refusal if check is not None
                                                                           else Refusal.NONE)
                s.over_budget = refused is Refusal.OVER_BUDGET
            return
        self._adopt(new, new_check, goal, outcome, optional, t_ce, scenario, c.charged_s, info, rec)

    def _thinking_s(self) -> float:
        """The simulated seconds charged before a plan for the perception, map and check it was made on
        (DriveOptions.perceive_s; none on a map given beforehand)."""
        o = self.setup.options
        return 0.0 if o.knowledge == "world" else o.perceive_s

    def _adopt(self, new, new_check, goal: str, outcome, optional: bool, t_ce: float, scenario, charged: float,
               info: dict, rec: CycleRecord) -> None:
        """Drive ``new`` from the committed end when it is ready in time (module docstring, 5)."""
        s, o = self.state, self.setup.options
        ready = s.t + self.setup.dt * np.ceil(charged / self.setup.dt - 1e-9)  # plans land on the controller's steps
        moving = rec.plan_status == "kept"
        if optional and rec.reason is Reason.IMPROVEMENT and not outcome.info.get("cost", np.inf) < \
                (1 - o.planning.flip_margin) * outcome.info.get("previous_cost", np.inf):
            info["kept_old"] = f"not cheaper by the flip margin ({o.planning.flip_margin:g})"
            return
        if optional and ready > t_ce + 1e-9:  # too late for the route it would replace, which still holds
            info["kept_old"] = "the new plan would be ready after the committed prefix ends"
            return
        s.no_plan = 0
        if not moving:  # the rover stands: the plan is driven once it is ready
            s.route = new.retimed(max(ready, s.t))
            rec.waited = charged > 0
        elif ready > t_ce + 1e-9:  # the rover reaches the end of its committed prefix first: it stops and waits
            stop_at(s, t_ce, rec)
            rec.waited = True
            return
        else:
            if path_flip(s.route.rows(t_ce)[:, 1:3], new.dense[:, 1:3], scenario.obstacles):
                self.trace.flips += 1
                rec.flip = True
            s.route = s.route.splice(t_ce, new)
        s.route_goal = goal
        s.driven_blind = not self.setup.planner.replans
        self._count_optimism(outcome.info.get("unknown_m", 0.0) if goal == "goal" else 0.0, scenario)
        rec.plan_status = "replanned" if goal == "goal" else "view"
        rec.predicted_collision_probability = new_check.collision_probability
        t_from = t_ce if moving else s.route.t_start
        self.trace.plans.append({"t": float(t_from), "cycle": int(rec.cycle), "goal": goal,
                                 "dense": s.route.rows(t_from)})

    def _count_optimism(self, unknown_m: float, scenario) -> None:
        """An adopted route that crosses ``unknown_m`` m of unseen space: counted, with the prior's chance that
        its unseen part holds rock (riskplan.driving.optimism.blocked_prior)."""
        self.state.route_unknown_m = float(unknown_m)
        if unknown_m > 0:
            o = self.setup.options.planning
            rho = o.rock_cover if o.rock_cover >= 0 else rock_cover(scenario)
            self.trace.optimism["optimistic_plans"] += 1
            self.trace.optimism["optimistic_blocked_prior"] += blocked_prior(rho, unknown_m, scenario.robot_radius)

    # -- driving -------------------------------------------------------------------------------------------------
    def _drive(self, rec: CycleRecord) -> bool:
        """Drive this cycle on the plant; False when the mission ends."""
        s, o = self.state, self.setup.options
        t_next = s.t + o.cycle_s
        if o.terrain_after and s.t >= o.terrain_change_s - 1e-9 and not s.terrain_changed:
            s.rover.terrain = terrain_named(o.terrain_after)   # the ground changes under the rover
            s.terrain_changed = True
            rec.terrain_change = o.terrain_after
        path, hit = self._track(int(round(o.cycle_s / self.setup.dt)), t_next)
        times = s.t + self.setup.dt * (1 + np.arange(len(path)))
        self.trace.true_path += [[float(t), *x] for t, x in zip(times, path)]
        self.trace.believed_path += [[float(t), *x] for t, x in zip(times, s.rover.believed_log)]
        s.rover.believed_log.clear()
        s.t = t_next
        if hit is not None:
            s.status = "collided"
            rec.collided_at = float(times[hit])
            return False
        return self._go_on()

    def _track(self, steps: int, t_next: float):
        """(true states (n, 5), index of the first step that meets the true world or None) of this cycle's
        ``steps`` steps: hold while the route has not begun, track it, hold once it has ended."""
        s = self.state
        if s.route is None or s.route.t_end <= s.t + 1e-9:
            return s.rover.hold(steps, s.world)
        path, hit = [], None
        wait = int(round(max(0.0, s.route.t_start - s.t) / self.setup.dt))
        if wait:
            held, hit = s.rover.hold(min(wait, steps), s.world)
            path.append(held)
        rows = s.route.rows(max(s.t, s.route.t_start), t_next)
        moved, h = s.rover.track(rows, s.world)
        hit = hit if hit is not None else (None if h is None else h + wait)
        path.append(moved)
        rest = steps - wait - (len(rows) - 1)
        if rest > 0:  # the route ended inside the cycle: the rover stops there
            held, h = s.rover.hold(rest, s.world)
            hit = hit if hit is not None else (None if h is None else steps - rest + h)
            path.append(held)
        path = np.concatenate([p for p in path if len(p)]) if any(len(p) for p in path) else np.zeros((0, 5))
        return path, hit

    def _go_on(self) -> bool:
        """After driving: whether the mission goes on, with its status set when it ends."""
        s, o = self.state, self.setup.options
        ended = s.route is not None and s.route.t_end <= s.t + 1e-9
        at_rest = abs(s.rover.true[3]) < 0.02 and abs(s.rover.true[4]) < 0.05
        if ended and s.route_goal == "goal" and self.setup.base.in_goal(s.rover.believed):
            s.status = "reached"
            return False
        if s.stop_reason and (s.route is None or ended) and at_rest:
            s.status = s.stop_reason
            return False
        if s.no_plan >= o.stop_after and (s.route is None or ended):
            if s.over_budget:
                s.status = "stopped_budget"
                return False
            s.dead_end = self._dead_end()
            if s.dead_end:  # stopped_no_route only at a real dead end; otherwise the ladder goes on trying
                s.status = "stopped_no_route"
                return False
        return s.t < o.max_time_s - 1e-9

    def _dead_end(self) -> str:
        """Why the latest map, from where the rover believes it stands, is a dead end ("" when it is not)."""
        doc = self.trace.maps[-1] if self.trace.maps else self.setup.base.to_dict()
        here = dict(doc, start=[float(v) for v in self.state.rover.believed])
        try:
            scenario = scenario_from_dict(here)
        except ValueError:  # the believed pose inside the map: the map's own start then
            scenario = scenario_from_dict(doc)
        return dead_end(scenario)

    # -- the result ----------------------------------------------------------------------------------------------
    def result(self) -> DriveResult:
        s, tr, o = self.state, self.trace, self.setup.options
        true = np.array(tr.true_path)
        goal_error = float(np.hypot(*(s.rover.true[:2] - self.setup.base.goal[:2])))
        summary = summarise(s.status, s.t, true, goal_error, tr.cycles, tr.flips, len(tr.captures), o.terrain,
                            self.adaptation.summary() if self.adaptation is not None else None)
        summary.update(dead_end=s.dead_end or None, **tr.optimism)
        return DriveResult(s.status, self.setup.world_doc, true, np.array(tr.believed_path),
                           tuple(c.to_dict() for c in tr.cycles), tuple(tr.plans), tuple(tr.captures),
                           tuple(tr.maps), summary, o.to_dict(), self.setup.seed, self.setup.planner.name)


def drive(scenario: Scenario, options: DriveOptions | None = None, seed: int = 0, *, planner=None, model=None,
          conformal=None, on_cycle=None, progress: bool = False) -> DriveResult:
    """One simulated mission on ``scenario`` (see the module docstring): a world drawn with ``seed``, the rover
    driving from its start to its goal. ``planner``: a drive planner (riskplan.driving.interface.DrivePlanner;
    default riskplan's); ``on_cycle(record)`` after every cycle; ``progress``: a bar per cycle on a terminal.
    Ctrl-C ends the mission with status "interrupted" and the cycles so far."""
    options = options if options is not None else DriveOptions()
    m = Mission(scenario, options, seed, planner, model, conformal, on_cycle)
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
                bar.set_postfix(t=f"{m.state.t:.0f}s", replans=sum(c.replanned for c in m.trace.cycles))
    except KeyboardInterrupt:
        m.state.status = "interrupted"
    finally:
        if bar is not None:
            bar.close()
    return m.result()


__all__ = ["Mission", "drive"]
