"""The commitment rule: what the rover drives whatever the planner does, and where it can always stop.

- The **committed end** is ``commit_s`` ahead of the rover on its route (on the route's dense rows): a new plan
  starts there, so the rover keeps driving while the planner thinks.
- The committed prefix always **ends at a safe stop**, point R (FASTER's rule, Tordesillas et al. 2019): the
  prefix itself and the nominal braking path from its end state are in the free space of the map of the moment,
  seen rocks and unknown space alike, and so is the rover tracking them in closed loop under every node of M.
  A route may run on into unseen space (riskplan.driving.optimism); the rover drives it only up to R, and R moves
  on as the camera sees more. :func:`keep_safe_stop` cuts the route back, one model step at a time, to R
  (riskplan.driving.rover.braking_path) when R comes before the committed end.
- :func:`stop_at` ends the route at a mission time: the rover brakes there.

Units: seconds of mission time, metres.
"""

from __future__ import annotations

import numpy as np

from riskplan.driving.rover import braking_path
from riskplan.planning.collision_probability import collision_probability


def committed_end(route, t: float, commit_s: float) -> float:
    """The mission time where the committed prefix ends: ``commit_s`` after ``t`` on the route's rows (clamped to
    the route)."""
    return float(route.dense[route.index(t + commit_s), 0])


def plan_start(state, commit_s: float):
    """(t_ce, x_ce): where a new plan starts, the end of the committed prefix (its time and nominal state), or the
    rover as it believes it stands when no route lies ahead."""
    if state.moving:
        t_ce = committed_end(state.route, state.t, commit_s)
        return t_ce, state.route.state_at(t_ce)
    return state.t, state.rover.believed


def stop_at(state, t: float, record) -> None:
    """End the route at mission time t (not before now): the rover brakes there."""
    if state.route is not None:
        state.route = state.route.truncated(max(t, state.t))
        record.plan_status = "stopping"


def prefix_with_braking(route, t_from: float, t: float, model) -> np.ndarray:
    """(T, 6) dense rows [t, x, y, theta, v_x, omega]: the route from ``t_from`` to ``t``, then the nominal
    braking path from its state at ``t`` (one model step apart)."""
    prefix = route.rows(t_from, t)
    stop = braking_path(model, route.state_at(t))
    dt = model.rover.dt
    tail = np.column_stack([t + dt * np.arange(1, len(stop)), stop[1:]])
    return np.vstack([prefix, tail])


def ensemble_clear(rows: np.ndarray, scenario, model, conformal) -> bool:
    """Whether the rover tracking ``rows`` (dense) under every node of M (the collision probability's closed-loop
    ensemble, riskplan.planning.collision_probability) keeps its disc out of the map's unknown space."""
    unknown = scenario.of_kind("unknown")
    if not len(unknown) or conformal is None:
        return True
    cp = collision_probability(scenario, rows, model, conformal)
    return bool(np.min(np.asarray(cp.clearance)[:, unknown]) >= 0.0)


def point_r(state, scenario, model, commit_s: float, conformal=None) -> float:
    """Point R (FASTER's rule): the latest mission time t <= the committed end such that the route from now to t
    and its nominal braking path from t are in the free space of ``scenario`` (seen rocks and unknown space), and
    the tracked ensemble under M (``conformal``; None: the nominal rover alone) keeps out of unknown space too.
    Now (state.t) when no such t lies ahead."""
    route, dt = state.route, model.rover.dt
    t_ce = committed_end(route, state.t, commit_s)
    rows = route.rows(state.t, t_ce)
    valid = scenario.is_valid(rows[:, 1:3])
    bad = np.flatnonzero(~valid)
    t = t_ce if not len(bad) else float(rows[max(bad[0] - 1, 0), 0])  # the prefix itself first
    while t > state.t + 1e-9:
        stop = braking_path(model, route.state_at(t))
        if scenario.is_valid(stop[:, :2]).all() and \
                ensemble_clear(prefix_with_braking(route, state.t, t, model), scenario, model, conformal):
            return t
        t -= dt
    return state.t


def keep_safe_stop(state, scenario, model, commit_s: float, record, conformal=None) -> None:
    """Cut the route back to point R (:func:`point_r`) when R comes before the committed end: the rover brakes
    there (module docstring); the record's commit_end is where the committed prefix ends ({t, state}), None when
    no route lies ahead."""
    if state.route is None or scenario is None or state.route.t_end <= state.t + 1e-9:
        record.commit_end = None
        return
    t_ce = committed_end(state.route, state.t, commit_s)
    t = point_r(state, scenario, model, commit_s, conformal)
    if t < t_ce - 1e-9:
        state.route = state.route.truncated(max(t, state.t))
        record.plan_status = "stopping"
    record.commit_end = {"t": float(min(max(t, state.t), state.route.t_end)),
                         "state": state.route.state_at(max(t, state.t)).tolist()}


__all__ = ["committed_end", "ensemble_clear", "keep_safe_stop", "plan_start", "point_r", "prefix_with_braking",
           "stop_at"]
