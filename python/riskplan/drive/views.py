"""Where a drive goes when it has no route to the goal it may drive: a place that shows more.

Three kinds of view point, tried in this order (:func:`view_targets`):

1. **A closer look** at the refused route's first risky stretch (:func:`closer_look`): the first point where
   the route comes within ``kappa`` boundary sigmas of an obstacle (clearance / sigma < kappa; at kappa 3 one
   obstacle alone carries about 1e-3), backed off ``lookback_m`` along the route. Perceived sigma grows with the
   square of the range (riskplan.perception.uncertainty), so looking from nearby shrinks what made the route
   too risky.
2. **Before the refused route skims unknown space** (riskplan.perception.next_view.route_view).
3. **Where the optimistic route leaves the seen space** (riskplan.perception.next_view.next_best_view; with
   ``settle`` when a seen route exists but was refused).

Each is pulled back along its approach until the rover disc keeps ``clearance_m`` off the map there, unseen
space included (:func:`pulled_back`): a view sits where the seen space ends, and a rover must not stop against
what it has not seen. Units: metres.
"""

from __future__ import annotations

import numpy as np

from riskplan.perception.next_view import NextViewOptions, ViewPlan, next_best_view, route_view

VIEW_TOLERANCE_M = 0.25   # m, how close a drive to a view point must get (its goal tolerance)
_MIN_STEP_M = 0.5         # m, a view nearer than this along the route to where the rover stands shows nothing new


def closer_look(scenario, route_xy: np.ndarray, kappa: float = 3.0, lookback_m: float = 0.5) -> ViewPlan:
    """The view before a route's first risky stretch (module docstring, 1); route_xy (T, >= 2) m."""
    p = np.asarray(route_xy, dtype=float)[:, :2]
    if len(p) < 2 or not len(scenario.obstacles):
        return ViewPlan(True, None, 0.0, 0.0, "nothing to look at")
    margin = scenario.sdf(p, per_obstacle=True) / np.maximum(scenario.sigmas, 1e-9)[None, :]
    risky = np.flatnonzero(margin.min(axis=1) < kappa)
    if not len(risky):
        return ViewPlan(True, None, 0.0, 0.0, f"the route keeps {kappa:g} sigma off every obstacle")
    along = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
    at = along[risky[0]] - lookback_m
    if at < _MIN_STEP_M:
        return ViewPlan(True, None, 0.0, 0.0, "the risky stretch is as close as a look can bring it")
    view = np.array([np.interp(at, along, p[:, 0]), np.interp(at, along, p[:, 1])])
    return ViewPlan(True, view, float(at), 0.0, "before the route's first risky stretch",
                    np.vstack([p[along < at], view]))


def pulled_back(scenario, view: ViewPlan, clearance_m: float):
    """(2,) the last point of ``view.approach`` where the rover disc keeps ``clearance_m`` (m) off the map, seen
    rocks and unknown space alike; None when no point of it is that clear."""
    way = np.asarray(view.approach if view.approach is not None else [view.view], dtype=float)
    clear = scenario.is_valid(way) & (scenario.sdf(way) >= clearance_m)
    return way[np.flatnonzero(clear).max()].copy() if clear.any() else None


def view_targets(result, scenario, refused, clearance_m: float) -> list:
    """Goal states [x, y, theta, 0, 0] (theta: facing away from the start) for the drive to try, in order
    (module docstring); ``refused``: the goal route that was refused (a Route), or None; ``result``: the
    perception of the map (its visibility says what was seen; None for a map known beforehand)."""
    views = []
    seen = result is not None and result.visibility is not None
    if refused is not None:
        views.append(closer_look(scenario, refused.dense[:, 1:3]))
        if seen:
            views.append(route_view(result, scenario, refused.dense[:, 1:3]))
    if seen:
        v = next_best_view(result, scenario)
        if v.view is None and v.route_seen:
            v = next_best_view(result, scenario, NextViewOptions(settle=True))
        views.append(v)
    start = np.asarray(scenario.start[:2], dtype=float)
    out = []
    for v in views:
        p = pulled_back(scenario, v, clearance_m) if v.view is not None else None
        if p is None or np.hypot(*(p - start)) <= VIEW_TOLERANCE_M:  # nowhere clear, or where it stands
            continue
        if any(np.hypot(p[0] - q[0], p[1] - q[1]) <= VIEW_TOLERANCE_M for q in out):
            continue
        out.append([float(p[0]), float(p[1]), float(np.arctan2(*(p - start)[::-1])), 0.0, 0.0])
    return out


__all__ = ["VIEW_TOLERANCE_M", "closer_look", "pulled_back", "view_targets"]
