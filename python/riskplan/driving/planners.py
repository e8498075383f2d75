"""How a drive plans: riskplan's planner (AO-RRT on a kept tree, then SCP), and the check every plan must pass
before it is driven. What a drive planner is: riskplan.driving.interface.DrivePlanner.

:class:`RiskplanPlanner`: the goal's tree is kept across replans (riskplan.planning.replan.Replanner: advanced
to the new start, updated with the new map, seeded with the rest of the route it was driving), grown by
``replan_iterations``; a new goal (a view point) takes a fresh tree of ``first_iterations``. With ``refine``, the
best AO-RRT plan is refined by SCP and kept when riskplan.plan's acceptance rule accepts it. A plan whose
predicted collision probability on the seen rocks exceeds the risk budget (the one verdict,
riskplan.planning.risk_budget.budget_verdict), or that meets a seen rock, is not driven. Unseen space is priced
(DrivePlanning.unknown, riskplan.driving.optimism): the route may cross it, and the commitment keeps the rover
out of it (riskplan.driving.commitment).
"""

from __future__ import annotations

import time

import numpy as np

from riskplan import _core
from riskplan.driving.interface import PlanOutcome, Refusal, RouteCheck
from riskplan.driving.optimism import seen_area_m2, unknown_cost_per_m
from riskplan.driving.route import Route
from riskplan.planning import aorrt_options
from riskplan.planning.collision_probability import collision_probability
from riskplan.planning.grid_route import PLANNER_MARGIN_M, grid_route
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.planning.replan import Replanner
from riskplan.planning.risk_budget import budget_verdict


def check_route(rows: np.ndarray, scenario, budget: float, model, conformal, control,
                unknown: str = "obstacle") -> RouteCheck:
    """The check a route ahead (dense rows (T, 6)) must pass on the map of the moment: every nominal substep in
    the free space (no perceived footprint; no unknown space either, unless ``unknown`` is "priced": then the
    route may cross it, and the commitment keeps the rover out of it, riskplan.driving.commitment) and a
    predicted collision probability on the seen rocks within ``budget`` (the one verdict, budget_verdict)."""
    if len(rows) < 2:
        return RouteCheck.passed(0.0)
    if unknown == "priced":
        scenario = scenario.seen
    if not scenario.is_valid(rows[:, 1:3]).all():
        return RouteCheck.refused(Refusal.MEETS_MAP, 1.0, "the route ahead meets the map (a seen rock" +
                                  (")" if unknown == "priced" else " or unseen space)"))
    p = collision_probability(scenario, rows, model, conformal, control).probability
    if budget_verdict("solved", True, p, budget)["over"]:
        return RouteCheck.refused(Refusal.OVER_BUDGET, p, f"the route ahead is over the risk budget ({p:.3g} > "
                                                          f"{budget:g})")
    return RouteCheck.passed(p)


class RiskplanPlanner:
    """riskplan's planner in a drive (module docstring); ``risk_weight`` overrides the options' (0: the
    risk-neutral peer)."""

    name = "riskplan"
    every_cycle = False
    looks = True
    deliberates = True
    replans = True

    def __init__(self, planning, model, conformal, risk_weight: float | None = None, refiner: str | None = None,
                 name: str | None = None):
        self.o = planning
        self.model, self.conformal = model, conformal
        self.name = name or self.name
        self.risk_weight = planning.risk_weight if risk_weight is None else float(risk_weight)
        self.refiner = refiner if refiner is not None else ("scp" if planning.refine else "none")
        self.trees: dict = {}       # goal (x, y) -> (Replanner, mission time of its root), oldest first
        self.keep_trees = 2         # the mission goal's tree and the latest view's
        self.refined: dict = {}     # goal -> (its last RefineResult, mission time of its start)
        self.deliberated_on = None  # (start xy, seen rocks, seen m^2) of the last deliberation

    def _map_news(self, scenario) -> tuple:
        return (np.asarray(scenario.start[:2], dtype=float), sum(o.kind != "unknown" for o in scenario.obstacles),
                seen_area_m2(scenario))

    def may_deliberate(self, scenario) -> bool:
        """Whether a deliberation on ``scenario`` could find what the last one did not: its start
        ``deliberate_again_m`` from the last one's, a seen rock more or fewer, or ``deliberate_again_seen_m2`` more
        ground seen. The same search on the same map from the same spot mostly finds the same refusal, at ~10 s
        of wall time for 30 000 iterations."""
        if self.deliberated_on is None or self.o.deliberate_again_m <= 0:
            return True
        xy, rocks, seen = self.deliberated_on
        now_xy, now_rocks, now_seen = self._map_news(scenario)
        return bool(np.hypot(*(now_xy - xy)) >= self.o.deliberate_again_m or now_rocks != rocks
                    or now_seen - seen >= self.o.deliberate_again_seen_m2)

    def options(self, iterations: int, cycle: int, chance_bound: float = 1.0, scenario=None):
        """AO-RRT's options of a fresh tree; unseen space priced from ``scenario``'s rock cover (a tree keeps
        the price it was grown with, so its costs stay exact)."""
        o = aorrt_options(risk_weight=self.risk_weight, max_iterations=int(iterations),
                          time_limit=_core.ITERATION_BUDGET_TIME_LIMIT,
                          seed=int(self.o.seed) + int(cycle), chance_bound=float(chance_bound))
        if scenario is not None and self.o.unknown == "priced":
            o = o.replace(unknown_cost_per_m=unknown_cost_per_m(self.o, scenario, self.model.rover.v_cmd_max,
                                                                o.time_weight))
        return o

    @staticmethod
    def map_of(doc: dict) -> dict:
        return doc

    def check(self, rows, scenario) -> RouteCheck:
        return check_route(rows, scenario, self.o.risk_budget, self.model, self.conformal, DEFAULT_CONTROL,
                           self.o.unknown)

    def _guide(self, tree, scenario) -> None:
        """With ``guide``: a grid route to this goal on the map (riskplan.planning.grid_route, AO-RRT's margin,
        unseen space passable when it is priced), every third cell, as the tree's guide; none when there is none."""
        if not self.o.guide:
            return
        route = grid_route(scenario, PLANNER_MARGIN_M, unknown="free" if self.o.unknown == "priced" else "blocked")
        tree.set_guide(route.path[::3] if route.found else np.zeros((0, 2)))

    def use_disturbance_set(self, conformal) -> None:
        """Plan and check with ``conformal`` from now on; the kept trees, built on the old M, go (the next plan
        grows a fresh tree)."""
        self.conformal = conformal
        self.trees.clear()

    def _refined(self, scenario, plan, key, t0: float, info: dict):
        """``plan`` refined by the SCP stage when a refiner is set (warm from this goal's last refinement), else
        ``plan``; the AO-RRT plan stays when the refinement fails (why, in ``info``)."""
        if self.refiner == "none":
            return plan
        from riskplan.refine.stage import refine_options, refine_plan
        last = self.refined.get(key)   # the goal's last refinement: the SCP's warm start
        refined, note = refine_plan(scenario, plan, self.refiner, self.model, self.conformal,
                                    refine_options({"progress": False}),
                                    warm=last[0] if last else None, advance=t0 - last[1] if last else 0.0)
        info["refined"] = refined is not None
        if refined is None:
            info["refiner_error"] = note
            return plan
        info["warm_start"] = refined.metrics.get("warm_start", "cold")
        self.refined = {key: (refined, t0)}
        return refined

    def plan(self, scenario, t0: float, route: Route | None, cycle: int, deliberate: bool = False) -> PlanOutcome:
        """A plan from the kept tree of this goal (a fresh one of ``first_iterations`` for a new goal).
        ``deliberate``: a fresh tree of ``deliberate_iterations``, for when the kept tree's best route was refused
        for its risk (the tree it replaces keeps its route when this one finds none)."""
        wall = time.perf_counter()
        key = tuple(round(float(v), 6) for v in scenario.goal) + (float(scenario.goal_tolerance_position),)
        kept = None if deliberate else self.trees.get(key)
        if deliberate:
            self.deliberated_on = self._map_news(scenario)
        info = {"warm": kept is not None, "deliberate": bool(deliberate)}
        if kept is None:
            iterations = self.o.deliberate_iterations if deliberate else self.o.first_iterations
            bound = self.o.risk_budget if self.o.chance_constraint else 1.0
            tree = Replanner(scenario, self.options(iterations, cycle + (7919 if deliberate else 0), bound, scenario),
                             self.model, self.conformal, unknown=self.o.unknown)
            self._guide(tree, scenario)
            plan = tree.plan()
        else:
            tree, tree_t0 = kept
            info["advance"] = tree.advance(scenario.start, max(0.0, t0 - tree_t0))
            info["update"] = tree.update(scenario)
            if route is not None:  # the rest of the route it drove, replayed from the new start
                controls, substeps = route.remaining(t0)
                if len(controls):
                    seeded = tree.seed(controls, substeps)
                    info["seed"] = seeded
                    if seeded["has_solution"]:  # the old route's cost on AO-RRT's scale, for the flip margin
                        info["previous_cost"] = float(seeded["cost"])
            iterations = self.o.replan_iterations
            self._guide(tree, scenario)
            plan = tree.plan(iterations)
        if deliberate and not plan.has_solution:  # keep the tree that has a route
            return PlanOutcome(None, iterations * self.o.iteration_s, time.perf_counter() - wall,
                               dict(info, status=plan.status, iterations=int(iterations)))
        self.trees.pop(key, None)
        self.trees[key] = (tree, t0)
        while len(self.trees) > self.keep_trees:  # the goal's and the latest view's: the oldest goes
            self.trees.pop(next(iter(self.trees)))
        info.update(status=plan.status, iterations=int(iterations), cost=float(plan.cost))
        charged = iterations * self.o.iteration_s
        if not plan.has_solution:
            return PlanOutcome(None, charged, time.perf_counter() - wall, info)
        final = self._refined(scenario, plan, key, t0, info)
        if self.refiner != "none":
            charged += self.o.refine_s
        dt = self.model.rover.dt
        info["collision_probability"] = float(final.metrics["collision_probability"])
        if "unknown_m" in final.metrics:
            info["unknown_m"] = float(final.metrics["unknown_m"])
        return PlanOutcome(Route.of_plan(t0, final, dt), charged, time.perf_counter() - wall, info)


__all__ = ["RiskplanPlanner", "check_route"]
