"""Where a drive goes when it has no route to the goal it may drive: a place that shows more.

First, without planning again, **the safe part of the refused route** (:func:`safe_prefix`): when the best route
to the goal is refused for its risk, the rover drives its longest prefix that, with the braking path at its end,
passes the check on its own, if that prefix is at least ``_MIN_STEP_M`` long. Perceived sigma grows with the
square of the range and with the sides of an obstacle not yet seen (riskplan.perception.uncertainty), so the
rover gets closer and looks again before it commits to the risky stretch, which may then be within the budget.

Then three kinds of view point, tried in this order (:func:`view_targets`), each planned to:

1. **A closer look** at the refused route's first risky stretch (:func:`closer_look`): the first point where
   the route comes within ``kappa`` boundary sigmas of an obstacle (clearance / sigma < kappa; at kappa 3 one
   obstacle alone carries about 1e-3), backed off ``lookback_m`` along the route. Perceived sigma grows with the
   square of the range (riskplan.perception.uncertainty), so looking from nearby shrinks what made the route
   too risky.
2. **Before the refused route skims unknown space** (riskplan.perception.next_view.route_view).
3. **Where the optimistic route leaves the seen space** (riskplan.perception.next_view.next_best_view; with
   ``settle`` when a seen route exists but was refused).

Each is pulled back along its approach to where the rover disc keeps a clearance off the map there, unseen
space included (:func:`pulled_back`: the planners' margin, half ``clearance_m``, ``clearance_m``, twice and four
times that; the farthest first): a view sits where the seen space ends, and how close to what it has not seen
a rover may stop is for the risk budget to say, which each plan there is checked against. At most
``max_targets`` are tried, in that order. Units: metres.
"""

from __future__ import annotations

import numpy as np

from riskplan import _core
from riskplan.perception.next_view import NextViewOptions, ViewPlan, next_best_view, route_view

_MARGIN_M = _core.DEFAULT_CLEARANCE_MARGIN   # m, the planners' hard-check clearance
VIEW_TOLERANCE_M = 0.25   # m, how close a drive to a view point must get (its goal tolerance)
_MIN_STEP_M = 0.5         # m, a view nearer than this along the route to where the rover stands shows nothing new


def safe_prefix(route, scenario, check, model):
    """The longest prefix of ``route`` (a riskplan.driving.route.Route) that passes ``check(rows, scenario)``
    together with the braking path from its end, as a Route that stops there; None when no prefix of at least
    ``_MIN_STEP_M`` does. Binary search over the dense rows: a longer prefix is never less risky."""
    from riskplan.driving.rover import braking_path

    rows = route.dense
    along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(rows[:, 1:3], axis=0).T))]

    def holds(k):
        stop = braking_path(model, rows[k, 1:])
        braking = np.column_stack([rows[k, 0] + model.rover.dt * np.arange(1, len(stop)), stop[1:]])
        return check(np.vstack([rows[:k + 1], braking]), scenario).ok

    lo = int(np.searchsorted(along, _MIN_STEP_M))
    if lo >= len(rows) - 1 or not holds(lo):
        return None
    hi = len(rows) - 1   # the whole route was refused
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return route.truncated(float(rows[lo, 0]))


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


def pulled_back(scenario, view: ViewPlan, clearance_m: float) -> list:
    """Points (2,) m of ``view.approach``, farthest along first: for rover-disc clearances of 0 (the planners'
    margin alone), half ``clearance_m``, ``clearance_m``, and twice and four times that, the last point of the
    approach that keeps that much off the map, seen rocks and unknown space alike. The farther a view, the more
    it shows; the farther back, the likelier a plan there passes the risk budget (which each plan is checked
    against). Empty when no point of the approach is clear."""
    way = np.asarray(view.approach if view.approach is not None else [view.view], dtype=float)
    clear = np.where(scenario.is_valid(way), scenario.sdf(way), -np.inf)
    out = []
    for c in (0.0, 0.5 * clearance_m, clearance_m, 2 * clearance_m, 4 * clearance_m):
        ok = np.flatnonzero(clear >= max(c, _MARGIN_M))
        if len(ok) and not any(np.allclose(way[ok.max()], p) for p in out):
            out.append(way[ok.max()].copy())
    return out


def view_targets(result, scenario, refused, clearance_m: float, max_targets: int = 4) -> list:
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
        for p in (pulled_back(scenario, v, clearance_m) if v.view is not None else []):
            if np.hypot(*(p - start)) <= VIEW_TOLERANCE_M:  # where it stands: shows nothing new
                continue
            if any(np.hypot(p[0] - q[0], p[1] - q[1]) <= VIEW_TOLERANCE_M for q in out):
                continue
            out.append([float(p[0]), float(p[1]), float(np.arctan2(*(p - start)[::-1])), 0.0, 0.0])
    return out[:max_targets]


__all__ = ["VIEW_TOLERANCE_M", "closer_look", "pulled_back", "safe_prefix", "view_targets"]
