"""When a drive replans: the reasons, as data, and the one rule that picks this cycle's.

nav2 says when to replan in a behaviour tree (``navigate_w_replanning_only_if_path_becomes_invalid``); here it is
:func:`why_replan`, checked in this order:

===============  ===================================================  =========
reason           when                                                 optional
===============  ===================================================  =========
START_BLOCKED    the map puts the plan's start inside an obstacle     no
NO_PLAN          there is no route ahead to drive                     no
ROUTE_REFUSED    the route ahead failed its check on this map         no
TO_VIEW          the route leads to a view point, not the goal        yes
SHORT_OF_GOAL    the route ahead was cut back at point R (its tail    yes
                 not yet seen free) and now stops short of the goal
IMPROVEMENT      an improvement try (DrivePlanning.improve_every)     yes
MODEL_CHANGED    the disturbance set M changed (riskplan.driving      yes
                 .adaptation)
EVERY_CYCLE      the planner replans every cycle (a costmap stack)    yes
===============  ===================================================  =========

An *optional* replan happens while the route ahead still passes its check: the new plan replaces it only when it
is ready in time (and, for an improvement, cheaper by ``flip_margin``); otherwise the old route stays. The
record's ``reason`` is the reason's sentence, or for ROUTE_REFUSED the check's own (riskplan.driving.interface
.RouteCheck.reason).
"""

from __future__ import annotations

import enum


class Reason(enum.Enum):
    """Why this cycle replans (module docstring); the value is the record's sentence."""

    START_BLOCKED = "the map puts the plan's start inside an obstacle"
    NO_PLAN = "no plan to drive"
    ROUTE_REFUSED = "the route ahead failed its check"
    TO_VIEW = "the route leads to a view, not the goal"
    SHORT_OF_GOAL = "the route ahead stops short of the goal"
    IMPROVEMENT = "improvement"
    MODEL_CHANGED = "the disturbance set changed"
    EVERY_CYCLE = "every cycle"

    @property
    def optional(self) -> bool:
        """Whether the route ahead still passes its check (module docstring)."""
        return self in _OPTIONAL


_OPTIONAL = frozenset({Reason.TO_VIEW, Reason.SHORT_OF_GOAL, Reason.IMPROVEMENT, Reason.MODEL_CHANGED,
                       Reason.EVERY_CYCLE})


def why_replan(*, start_blocked: bool, moving: bool, check, to_view: bool, improve: bool, model_changed: bool,
               every_cycle: bool, short_of_goal: bool = False) -> Reason | None:
    """This cycle's reason to replan (module docstring), or None to keep driving the route ahead. ``check``: the
    route ahead's RouteCheck on this map (None when there is no route ahead or no map)."""
    if start_blocked:
        return Reason.START_BLOCKED
    if not moving:
        return Reason.NO_PLAN
    if not check.ok:
        return Reason.ROUTE_REFUSED
    if to_view:
        return Reason.TO_VIEW
    if short_of_goal:
        return Reason.SHORT_OF_GOAL
    if improve:
        return Reason.IMPROVEMENT
    if model_changed:
        return Reason.MODEL_CHANGED
    if every_cycle:
        return Reason.EVERY_CYCLE
    return None


__all__ = ["Reason", "why_replan"]
