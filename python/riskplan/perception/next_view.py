"""Where to capture next when what was seen holds no route: goal-directed frontier exploration.

A perceived map carries the space no capture saw as obstacles
(:mod:`riskplan.perception.visibility`), so after a few captures the seen
space may hold no route from the start to the goal: the planner then
answers "no solution", which is safe but leaves the rover where it is. A
rover in that state drives to where the seen space ends in the direction of
the goal and looks again. This module chooses that place, with the
free-space assumption of navigation in unknown terrain (as in D* Lite
planners): plan as if unknown space were free, and go to where that plan
leaves what was seen.

On a grid of ``grid_m`` cells over the workspace (cell centres; seen or
unknown as in :meth:`~riskplan.perception.visibility.Visibility.seen_mask`):

1. **The safe seen region**: the cells where the perceived scenario (its
   detected obstacles and unknown-space polygons, exactly as the planner
   sees them) leaves the rover disc at least ``clearance_m`` of clearance
   (by default the planners' own clearance margin),
   8-connected to the start. If it reaches the goal region, the seen space
   holds a route and no view is needed (``route_seen``).
2. **The optimistic route**: the shortest 8-connected grid path from the
   start to the goal that keeps the rover disc ``clearance_m`` off every
   *detected* obstacle and inside the workspace (a gap the seen rocks close
   stays closed: looking again will not widen it). Cells off the safe seen
   cells (unknown, or too close to unknown space) count as free at
   ``unknown_cost`` times their length, so a route through seen space is
   preferred where one nearly as short exists.
3. **The next view** is the last cell of the optimistic route in the safe
   seen region: where the route leaves what was seen. The rover reaches it
   through seen free space (``drive_m``) and captures again.
4. A view within ``min_spacing_m`` of an earlier sensor origin would show
   little new (the route runs into a shadow that origin already looked
   into): the route's cells off the seen region within ``min_spacing_m`` past
   it are then taken as blocked and the optimistic route is found again, at
   most ``max_tries`` times.

**Looking at what a planned route skims** (:func:`route_view`). A seen route
can still pass close to unknown space: a rock hidden just inside it would be
met with no margin. Given the planner's route, the view is a point on it
``lookback_m`` before the first stretch that comes within ``skim_m`` of an
unknown-space polygon (then half that, then the stretch itself, where an
earlier origin lies within ``min_spacing_m``; then the next stretch). The
rover drives its own route there, looks, and plans again.

With ``settle``, a seen route does not end the search: while the optimistic
route still leaves the safe seen region (a shorter way through unknown
space may exist), the next view is where it *first* leaves it. Off by
default: a rover that has a route drives it. (On the six maps of
``benchmarks/bench_perceived_plans.py`` it adds no capture at the default
``unknown_cost``.)

Units: metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from riskplan import _core
from riskplan.option_table import OptionTable, option
from riskplan.risk.grid import cell_centres, grid_graph, grid_path
from riskplan.scenario.model import core_shape

_MARGIN_M = _core.DEFAULT_CLEARANCE_MARGIN   # AO-RRT's hard-check margin and the SCP's d_safe (m)


@dataclass(frozen=True)
class NextViewOptions(OptionTable):
    clearance_m: float = option(_MARGIN_M, "[0, inf)", "m",
                                "rover-disc clearance kept from the perceived map: the planners' margin")
    grid_m: float = option(0.05, "(0, inf)", "m", "grid cell: fine enough for the gaps a rover disc passes")
    unknown_cost: float = option(2.0, "[1, inf)", "-", "length factor of an unknown cell on the optimistic route")
    min_spacing_m: float = option(1.0, "[0, inf)", "m", "a view this close to an earlier origin is not taken")
    max_tries: int = option(8, "[1, 1000]", "-", "optimistic routes tried before giving up")
    settle: bool = option(False, "", "-", "also look again while a seen route exists but the optimistic route "
                                          "leaves it")
    skim_m: float = option(0.2, "[0, inf)", "m", "route_view: a planned route this close to unknown space (rover "
                                                 "clearance) skims it")
    lookback_m: float = option(1.0, "[0, inf)", "m", "route_view: look from this far along the route before the "
                                                     "skimming stretch")


@dataclass(frozen=True)
class ViewPlan:
    """What the seen space allows and where to look next.

    route_seen: the goal region is reachable through the safe seen region (grid check; the planner decides).
    view: (2,) m, where to capture next; None when the route is seen (with ``settle``: when the optimistic
        route is) or no view would help (``reason``).
    drive_m: length of a grid route from the start to the view through the safe seen region (m).
    unknown_ahead_m: length of the optimistic route through unknown cells past the view (m).
    approach: (P, 2) m, the way from the start to the view (the optimistic route's cells up to it; for
        :func:`route_view`, the planned route up to it), None without a view. A rover that must stop farther
        back than the view walks back along it.
    """

    route_seen: bool
    view: np.ndarray | None
    drive_m: float
    unknown_ahead_m: float
    reason: str
    approach: np.ndarray | None = None


def _nearest(mask: np.ndarray, centres: np.ndarray, point: np.ndarray, within: float):
    """The flat index of the mask cell whose centre is nearest point, if within ``within`` m; else None."""
    idx = np.flatnonzero(mask.ravel())
    if len(idx) == 0:
        return None
    d = np.linalg.norm(centres[idx] - point, axis=1)
    k = int(np.argmin(d))
    return int(idx[k]) if d[k] <= within else None


@dataclass(frozen=True)
class _SeenGrid:
    """The grid of :func:`next_best_view` over the workspace: cell centres (nx ny, 2) m, the seen cells and the
    safe seen region 8-connected to the start's cell (both (nx, ny) bool), that cell's flat index, and whether
    the region reaches the goal region."""

    cell: float
    centres: np.ndarray
    inside: np.ndarray
    seen: np.ndarray
    safe: np.ndarray
    region: np.ndarray
    start: int
    route_seen: bool


def _seen_grid(result, scenario, options: NextViewOptions):
    """The :class:`_SeenGrid` of a perceived map, or a ViewPlan when the start has no safe seen cell."""
    cell = options.grid_m
    seen = result.visibility.seen_mask(scenario.workspace, cell)
    centres = cell_centres(scenario.workspace, cell, indexing="ij").reshape(-1, 2)
    r = scenario.robot_radius
    w, h = scenario.workspace
    inside = ((centres[:, 0] >= r) & (centres[:, 0] <= w - r) & (centres[:, 1] >= r) & (centres[:, 1] <= h - r))
    reach_start = r + result.unknown_options.keep_clear_m + cell   # the start's keep-clear disc, and one cell
    safe = (inside & (scenario.sdf(centres) >= options.clearance_m)).reshape(seen.shape)
    s = _nearest(safe, centres, np.asarray(scenario.start[:2], dtype=float), reach_start)
    if s is None:
        return ViewPlan(False, None, 0.0, 0.0, "the rover disc at the start has no safe seen cell around it")
    labels, _ = ndimage.label(safe, structure=np.ones((3, 3), dtype=bool))
    region = labels == labels.ravel()[s]
    in_goal = np.linalg.norm(centres - np.asarray(scenario.goal[:2], dtype=float), axis=1) \
        <= scenario.goal_tolerance_position
    return _SeenGrid(cell, centres, inside, seen, safe, region, s, bool((region.ravel() & in_goal).any()))


def next_best_view(result, scenario, options: NextViewOptions = NextViewOptions()) -> ViewPlan:
    """Where to capture next on a perceived map (see the module docstring).

    result: the :class:`~riskplan.perception.pipeline.PerceptionResult` (with unknown space on);
    scenario: the perceived :class:`~riskplan.scenario.Scenario` built from it (start, goal, workspace,
    rover radius and the obstacles the planner uses)."""
    if result.visibility is None:
        raise ValueError("next_best_view: the perception ran without unknown space "
                         "(UnknownSpaceOptions.enabled is False), so nothing says what was seen")
    grid = _seen_grid(result, scenario, options)
    if isinstance(grid, ViewPlan):
        return grid
    if grid.route_seen and not options.settle:
        return ViewPlan(True, None, 0.0, 0.0, "the seen space holds a route to the goal")
    return _optimistic_view(grid, result, scenario, options)


def _optimistic_view(g: _SeenGrid, result, scenario, options: NextViewOptions) -> ViewPlan:
    """Steps 2-4 of the module docstring: the optimistic route and where it leaves the seen region."""
    centres, cell, region = g.centres, g.cell, g.region
    detected = [_core.Obstacle(core_shape(o.to_dict(exact=True)), o.sigma) for o in result.obstacles]
    clear = (np.asarray(_core.ObstacleField(detected, scenario.robot_radius).min_clearance(centres)) if detected
             else np.full(len(centres), np.inf))
    passable = (g.inside & (clear >= options.clearance_m)).reshape(g.seen.shape)
    cost = np.where(g.safe, 1.0, options.unknown_cost)   # off the safe seen cells: as if unknown
    origins = np.asarray(result.visibility.origins, dtype=float)
    goal = np.asarray(scenario.goal[:2], dtype=float)
    for _ in range(options.max_tries):
        end = _nearest(passable, centres, goal, scenario.goal_tolerance_position + cell)
        passable.ravel()[g.start] = True
        if end is None:
            break
        dist, pred = dijkstra(grid_graph(passable, cost, cell), indices=g.start, return_predecessors=True)
        if not np.isfinite(dist[end]):
            break
        path = grid_path(pred, end)
        on_region = region.ravel()[path]
        if on_region.all():
            return ViewPlan(True, None, 0.0, 0.0, "the optimistic route lies in the seen space")
        # no seen route: where the route last leaves the start's seen region; a seen route: where it first does
        last = int(np.flatnonzero(on_region).max()) if not g.route_seen else int(np.argmin(on_region)) - 1
        view = centres[path[last]]
        ahead = path[last + 1:]
        if len(origins) == 0 or np.min(np.linalg.norm(origins - view, axis=1)) >= options.min_spacing_m:
            steps = np.linalg.norm(np.diff(centres[path[last:]], axis=0), axis=1)
            unknown_ahead = float(np.sum(steps * ~g.seen.ravel()[ahead]))
            drive = dijkstra(grid_graph(region, np.ones_like(cost), cell), indices=g.start)[path[last]]
            return ViewPlan(g.route_seen, view.copy(), float(drive), unknown_ahead,
                            "where the optimistic route leaves the seen space", centres[path[:last + 1]].copy())
        # too close to an earlier origin: block the route's cells off the region within min_spacing_m past the view
        # (the shadow that origin already looked into) and try again
        near = [k for k in ahead if np.linalg.norm(centres[k] - view) <= max(options.min_spacing_m, 2 * cell)
                and k != end and not region.ravel()[k]]
        passable.ravel()[near] = False
    if g.route_seen:
        return ViewPlan(True, None, 0.0, 0.0, "the seen space holds a route to the goal; no shorter one through "
                                              "unknown space leaves it away from the earlier origins")
    return ViewPlan(False, None, 0.0, 0.0, "no route to the goal region, even through unknown space, "
                                           "leaves the seen space away from the earlier origins")


def route_view(result, scenario, route, options: NextViewOptions = NextViewOptions()) -> ViewPlan:
    """Where to look again before driving a planned ``route`` (T, >= 2) m [x, y, ...] that skims unknown space
    (see the module docstring); ``view`` None when it keeps ``skim_m`` off every unknown-space polygon, or every
    skimming stretch was looked at from nearby already. ``drive_m``: the route's length up to the view (m);
    ``unknown_ahead_m``: the length of the stretch it skims (m).

    result, scenario: as for :func:`next_best_view` (the scenario's obstacles of kind "unknown" are the
    unknown-space polygons)."""
    if result.visibility is None:
        raise ValueError("route_view: the perception ran without unknown space (UnknownSpaceOptions.enabled is False)")
    path = np.asarray(route, dtype=float)
    if path.ndim != 2 or path.shape[1] < 2 or len(path) < 2 or not np.all(np.isfinite(path[:, :2])):
        raise ValueError(f"route_view: route must be finite (T >= 2, >= 2) [x, y, ...] m, got shape {path.shape}")
    p = path[:, :2]
    unknown = scenario.of_kind("unknown")
    if not len(unknown):
        return ViewPlan(True, None, 0.0, 0.0, "the map holds no unknown space")
    skim = scenario.sdf(p, per_obstacle=True)[:, unknown].min(axis=1) < options.skim_m
    if not skim.any():
        return ViewPlan(True, None, 0.0, 0.0, f"the route keeps {options.skim_m:g} m off unknown space")
    along = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    origins = np.asarray(result.visibility.origins, dtype=float)
    edges = np.flatnonzero(np.diff(np.r_[0, skim.astype(int), 0]))   # [start, end) of each skimming stretch
    for a, b in zip(edges[::2], edges[1::2]):
        for back in (options.lookback_m, 0.5 * options.lookback_m, 0.0):
            at = max(0.0, along[a] - back)
            view = np.array([np.interp(at, along, p[:, 0]), np.interp(at, along, p[:, 1])])
            if len(origins) == 0 or np.min(np.linalg.norm(origins - view, axis=1)) >= options.min_spacing_m:
                upto = along < at
                return ViewPlan(True, view, float(at), float(along[b - 1] - along[a]),
                                "before the planned route skims unknown space", np.vstack([p[upto], view]))
    return ViewPlan(True, None, 0.0, 0.0, "every stretch of the route that skims unknown space was looked at "
                                          "from nearby already")
