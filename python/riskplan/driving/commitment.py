"""The commitment rule: what the rover drives whatever the planner does, and where it can always stop.

- The **committed end** is ``commit_s`` ahead of the rover on its route (on the route's dense rows): a new plan
  starts there, so the rover keeps driving while the planner thinks.
- The committed prefix always **ends at a safe stop**: the nominal braking path from its end state is in the free
  space of the map of the moment. :func:`keep_safe_stop` cuts the route back, one model step at a time, to the last
  such point (riskplan.driving.rover.braking_path).
- :func:`stop_at` ends the route at a mission time: the rover brakes there.

Units: seconds of mission time, metres.
"""

from __future__ import annotations

from riskplan.driving.rover import braking_path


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


def keep_safe_stop(state, scenario, model, commit_s: float, record) -> None:
    """Cut the route back until the braking path from the committed end is clear on ``scenario`` (module
    docstring); the record's commit_end is where it ends ({t, state}), None when no route lies ahead."""
    if state.route is None or scenario is None or state.route.t_end <= state.t + 1e-9:
        record.commit_end = None
        return
    t_ce = committed_end(state.route, state.t, commit_s)
    t = t_ce
    while t > state.t + 1e-9:
        stop = braking_path(model, state.route.state_at(t))
        if scenario.is_valid(stop[:, :2]).all():
            break
        t -= model.rover.dt
    if t < t_ce - 1e-9:
        state.route = state.route.truncated(max(t, state.t))
        record.plan_status = "stopping"
    record.commit_end = {"t": float(min(max(t, state.t), state.route.t_end)),
                         "state": state.route.state_at(max(t, state.t)).tolist()}


__all__ = ["committed_end", "keep_safe_stop", "plan_start", "stop_at"]
