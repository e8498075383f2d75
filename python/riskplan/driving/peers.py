"""The planners a drive is measured against (benchmarks/bench_drive.py), each a drive planner in the sense of
riskplan.driving.planners, and :func:`drive_planner`, which builds any of them by name.

========  =====================================================================================================
name      what it is
========  =====================================================================================================
riskplan  riskplan's defaults, replanning (riskplan.driving.planners.RiskplanPlanner)
once      riskplan planning once, on the first perception, and driving that plan to its end without checking
          it again (no replanning). It plans on the detected obstacles only: a planner that never looks again
          cannot treat the space it has not seen as blocked, or it would never leave the start.
neutral   riskplan risk-neutral (AO-RRT's w_risk 0), replanning, with riskplan's check and budget
costmap   a costmap stack as rover teams run nav2 (:class:`CostmapPlanner`), replanning every cycle
oracle    riskplan on the true world, fully known (DriveOptions.knowledge "world")
========  =====================================================================================================

:class:`CostmapPlanner`. The perceived map is rasterised at ``cell_m`` into nav2's inflation-layer costs: a cell
whose rover disc meets an obstacle is lethal; beyond it the cost decays as 252 exp(-cost_scaling c) with the
disc's clearance c (m) and is 0 past ``inflation_m``. Unknown space counts as free (nav2's default,
``track_unknown_space: false``). A shortest 8-connected path over the non-lethal cells, each step weighted by its
length times (1 + ``cost_weight`` cost / 252), is found with scipy.sparse.csgraph's Dijkstra, and a reference the
rover can drive is made from it by pure pursuit on the nominal model (``speed_mps``, ``lookahead_m``). Its check
is the costmap's: the route ahead must not enter a lethal cell. The same tracking controller, commit horizon and
safe stop as riskplan's follow the reference. Units: metres, seconds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from riskplan.driving.interface import PlanOutcome, Refusal, RouteCheck
from riskplan.driving.planners import RiskplanPlanner
from riskplan.driving.route import Route
from riskplan.errors import RiskplanError
from riskplan.option_table import OptionTable, option
from riskplan.planning.collision_probability import collision_probability
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.planning.trajectory import Trajectory
from riskplan.risk.grid import cell_centres, grid_graph, grid_path

PEERS = ("riskplan", "once", "neutral", "costmap", "oracle")

_LETHAL = 254.0
_INSCRIBED = 252.0


def without_unknown(doc: dict) -> dict:
    """A scenario document with its obstacles of kind unknown dropped."""
    return dict(doc, obstacles=[o for o in doc["obstacles"] if o.get("kind", "rock") != "unknown"])


class OncePlanner(RiskplanPlanner):
    """riskplan planning once (module docstring)."""

    name = "once"
    looks = False
    replans = False

    @staticmethod
    def map_of(doc: dict) -> dict:
        return without_unknown(doc)


@dataclass(frozen=True)
class CostmapOptions(OptionTable):
    """The costmap peer (module docstring); defaults are nav2's inflation layer's and a small rover's."""

    cell_m: float = option(0.05, "(0, inf)", "m", "costmap resolution (nav2's default)")
    inflation_m: float = option(0.55, "[0, inf)", "m", "clearance beyond which a cell costs nothing")
    cost_scaling: float = option(3.0, "[0, inf)", "1/m", "the cost's exponential decay rate")
    cost_weight: float = option(2.0, "[0, inf)", "-", "a step's length factor at the inscribed cost")
    speed_mps: float = option(0.35, "(0, inf)", "m/s", "cruise speed of the reference")
    lookahead_m: float = option(0.4, "(0, inf)", "m", "pure pursuit's lookahead")
    iteration_s: float = option(1e-6, "[0, inf)", "s", "simulated time charged per costmap cell searched")


class CostmapPlanner:
    """A nav2-style costmap stack (module docstring)."""

    name = "costmap"
    every_cycle = True
    looks = False
    deliberates = False
    replans = True

    def __init__(self, model, conformal, options: CostmapOptions = CostmapOptions()):
        self.model, self.conformal, self.o = model, conformal, options
        self.plans = 0      # plans made: the first is cold, every later one warm (the costmap keeps no tree)

    @staticmethod
    def map_of(doc: dict) -> dict:
        return without_unknown(doc)

    def check(self, rows, scenario) -> RouteCheck:
        if len(rows) < 2:
            return RouteCheck.passed(0.0)
        if not scenario.is_valid(rows[:, 1:3]).all():
            return RouteCheck.refused(Refusal.MEETS_MAP, 1.0, "the route ahead enters a lethal cell")
        p = collision_probability(scenario, rows, self.model, self.conformal, DEFAULT_CONTROL).probability
        return RouteCheck.passed(p)   # the costmap has no risk budget: p is reported, not used

    def use_disturbance_set(self, conformal) -> None:
        """The M the route ahead's reported collision probability uses from now on."""
        self.conformal = conformal

    def costs(self, scenario) -> tuple:
        """(centres (nx, ny, 2) m, cost (nx, ny) in [0, 254]): nav2's inflation costs of the scenario's cells."""
        centres = cell_centres(scenario.workspace, self.o.cell_m, indexing="ij")
        flat = centres.reshape(-1, 2)
        clear = scenario.sdf(flat) if len(scenario.obstacles) else np.full(len(flat), np.inf)
        cost = np.where(clear <= self.o.inflation_m, _INSCRIBED * np.exp(-self.o.cost_scaling * np.maximum(clear, 0)),
                        0.0)
        cost = np.where(scenario.is_valid(flat), cost, _LETHAL)
        return centres, cost.reshape(centres.shape[:2])

    def plan(self, scenario, t0: float, route, cycle: int, deliberate: bool = False) -> PlanOutcome:
        self.plans += 1
        wall = time.perf_counter()
        centres, cost = self.costs(scenario)
        passable = cost < _LETHAL
        flat = centres.reshape(-1, 2)
        start = _nearest_cell(flat, passable.ravel(), scenario.start[:2])
        goal = _nearest_cell(flat, passable.ravel(), scenario.goal[:2])
        charged = passable.size * self.o.iteration_s
        if start is None or goal is None:
            return PlanOutcome(None, charged, time.perf_counter() - wall, {"status": "no_solution"})
        graph = grid_graph(passable, 1.0 + self.o.cost_weight * cost / _INSCRIBED, self.o.cell_m)
        dist, pred = dijkstra(graph, indices=start, return_predecessors=True)
        if not np.isfinite(dist[goal]):
            return PlanOutcome(None, charged, time.perf_counter() - wall, {"status": "no_solution"})
        waypoints = np.vstack([flat[grid_path(pred, goal)], np.asarray(scenario.goal[:2], dtype=float)])
        plan = pursue(self.model, np.asarray(scenario.start, dtype=float), waypoints, self.o.speed_mps,
                      self.o.lookahead_m, scenario.goal_tolerance_position)
        if plan is None:
            return PlanOutcome(None, charged, time.perf_counter() - wall, {"status": "no_solution",
                                                                         "why": "pure pursuit did not arrive"})
        return PlanOutcome(Route.of_plan(t0, plan, self.model.rover.dt), charged, time.perf_counter() - wall,
                           {"status": "solved", "cost": float(dist[goal]), "warm": self.plans > 1})


def _nearest_cell(flat, passable, point):
    idx = np.flatnonzero(passable)
    if not len(idx):
        return None
    d = np.hypot(*(flat[idx] - np.asarray(point, dtype=float)).T)
    return int(idx[np.argmin(d)]) if d.min() <= 0.25 else None


def pursue(model, start, waypoints, speed_mps: float, lookahead_m: float, tolerance_m: float,
           max_time_s: float = 300.0):
    """A reference (a Trajectory of one-step edges) of the nominal model following ``waypoints`` (P, 2) by pure
    pursuit from ``start`` (5,): one held command per model step, the speed eased in sharp turns and near the
    end; None when it does not come within ``tolerance_m`` of the last waypoint in ``max_time_s``."""
    p = model.rover
    rover = model.rover_model()
    dt, x = p.dt, np.asarray(start, dtype=float)
    rows, controls = [np.r_[0.0, x]], []
    seg = np.diff(waypoints, axis=0)
    along = np.r_[0.0, np.cumsum(np.hypot(*seg.T))]
    goal = waypoints[-1]
    for step in range(int(max_time_s / dt)):
        if np.hypot(*(x[:2] - goal)) <= 0.5 * tolerance_m and abs(x[3]) < 0.05:
            break
        s = along[np.argmin(np.hypot(*(waypoints - x[:2]).T))]
        target = np.array([np.interp(s + lookahead_m, along, waypoints[:, 0]),
                           np.interp(s + lookahead_m, along, waypoints[:, 1])])
        rel = target - x[:2]
        alpha = np.arctan2(rel[1], rel[0]) - x[2]
        alpha = (alpha + np.pi) % (2 * np.pi) - np.pi
        dist_goal = np.hypot(*(goal - x[:2]))
        v = speed_mps * max(0.0, np.cos(alpha)) * min(1.0, dist_goal / (2 * lookahead_m))
        omega = 2.0 * max(v, 0.1) * np.sin(alpha) / lookahead_m
        u = np.clip([v, omega], [0.0, p.omega_cmd_min], [p.v_cmd_max, p.omega_cmd_max])
        x = np.asarray(rover.rollout(x, u, 1, np.zeros(2)))[-1]
        controls.append(u)
        rows.append(np.r_[(step + 1) * dt, x])
    else:
        return None
    if not controls:
        return None
    return Trajectory.of_controls(np.array(rows), np.array(controls), np.ones(len(controls), dtype=int), dt)


def drive_planner(name: str, options, model, conformal):
    """(planner, options) for the peer ``name`` (PEERS) on the drive options ``options`` (the oracle's differ:
    knowledge "world")."""
    from dataclasses import replace

    if name == "riskplan":
        return RiskplanPlanner(options.planning, model, conformal), options
    if name == "once":
        return OncePlanner(options.planning, model, conformal), options
    if name == "neutral":
        return RiskplanPlanner(options.planning, model, conformal, risk_weight=0.0, name="neutral"), options
    if name == "costmap":
        return CostmapPlanner(model, conformal), options
    if name == "oracle":
        return RiskplanPlanner(options.planning, model, conformal, name="oracle"), replace(options, knowledge="world")
    raise RiskplanError(f"planner must be one of {', '.join(PEERS)}, got {name!r}")


__all__ = ["CostmapOptions", "CostmapPlanner", "OncePlanner", "PEERS", "drive_planner", "pursue", "without_unknown"]
