"""Is there a way at all? A grid search, independent of AO-RRT, for a route from start to goal.

The workspace is rasterised at ``cell_m`` (riskplan.risk.grid's one grid); a cell is passable when the rover disc
at its centre keeps ``clearance_m`` off every obstacle (unseen space passable too when ``unknown`` is "free", as a
drive's optimistic route may cross it) and lies inside the workspace. A shortest 8-connected path over passable
cells (scipy.sparse.csgraph's Dijkstra, as Smac's and hybrid-A*'s 2-D heuristics use) joins the cells nearest
the start and the goal. Used for

- ``route_exists`` in benchmarks/bench_drive.py: on the drawn world, with the rover disc plus kappa(alpha) sigma
  at the perception's sigma floor;
- the drive's dead-end test (riskplan.driving.recovery): ``stopped_no_route`` only when no route leads to the goal
  through seen-free and unknown space.

A grid route ignores the rover's dynamics (a disc that turns on the spot), so it may find a way a car-like rover
cannot take; it never misses one wider than its cells by more than a cell. Units: metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import dijkstra

from riskplan import _core
from riskplan.risk.grid import cell_centres, grid_graph, grid_path

#: how a grid route counts the scenario's obstacles of kind unknown
UNKNOWN_AS = ("free", "blocked")

#: the clearance (m) a grid route keeps for the planner: AO-RRT's hard margin (AoRrtOptions.clearance_margin's
#: default, one definition in C++), so that it finds the passages the planner may take
PLANNER_MARGIN_M = _core.DEFAULT_CLEARANCE_MARGIN


@dataclass(frozen=True)
class GridRoute:
    """``found``; ``path`` (P, 2) m, the cell centres from the start's cell to the goal's, then the goal (empty when
    not found); ``length_m``; ``why`` a sentence when not found ("" when found)."""

    found: bool
    path: np.ndarray
    length_m: float
    why: str = ""


def passable_cells(scenario, clearance_m: float = 0.0, cell_m: float = 0.1, unknown: str = "free") -> tuple:
    """(centres (nx, ny, 2) m, passable (nx, ny) bool): the module docstring's rule."""
    if unknown not in UNKNOWN_AS:
        raise ValueError(f"grid route: unknown must be one of {', '.join(UNKNOWN_AS)}, got {unknown!r}")
    if not (np.isfinite(clearance_m) and clearance_m >= 0):
        raise ValueError(f"grid route: clearance_m must be finite and >= 0 m, got {clearance_m!r}")
    world = scenario.seen if unknown == "free" else scenario
    centres = cell_centres(scenario.workspace, cell_m, indexing="ij")
    flat = centres.reshape(-1, 2)
    r = scenario.robot_radius
    inside = ((flat >= r) & (flat <= np.asarray(scenario.workspace, dtype=float) - r)).all(axis=1)
    clear = world.sdf(flat) if len(world.obstacles) else np.full(len(flat), np.inf)
    return centres, (inside & (clear >= clearance_m)).reshape(centres.shape[:2])


def grid_route(scenario, clearance_m: float = 0.0, cell_m: float = 0.1, unknown: str = "free") -> GridRoute:
    """The shortest grid route from the scenario's start to its goal region (module docstring)."""
    centres, passable = passable_cells(scenario, clearance_m, cell_m, unknown)
    flat, ok = centres.reshape(-1, 2), passable.ravel()
    idx = np.flatnonzero(ok)
    if not len(idx):
        return GridRoute(False, np.zeros((0, 2)), np.inf, "no cell keeps the clearance")
    start = idx[np.argmin(np.hypot(*(flat[idx] - scenario.start[:2]).T))]
    near_goal = np.hypot(*(flat[idx] - scenario.goal[:2]).T)
    goals = idx[near_goal <= max(scenario.goal_tolerance_position, cell_m)]
    if np.hypot(*(flat[start] - scenario.start[:2])) > 2 * cell_m:
        return GridRoute(False, np.zeros((0, 2)), np.inf, "the start's cell does not keep the clearance")
    if not len(goals):
        return GridRoute(False, np.zeros((0, 2)), np.inf, "no cell of the goal region keeps the clearance")
    dist, pred = dijkstra(grid_graph(passable, np.ones(passable.shape), cell_m), indices=int(start),
                          return_predecessors=True)
    best = goals[np.argmin(dist[goals])]
    if not np.isfinite(dist[best]):
        return GridRoute(False, np.zeros((0, 2)), np.inf,
                         "no way through " + ("seen-free and unknown space" if unknown == "free" else "free space"))
    path = np.vstack([flat[grid_path(pred, int(best))], scenario.goal[:2]])
    return GridRoute(True, path, float(dist[best]))


__all__ = ["GridRoute", "PLANNER_MARGIN_M", "UNKNOWN_AS", "grid_route", "passable_cells"]
