"""What a drive asks of its planner: the :class:`DrivePlanner` protocol, and the typed values it answers with.

A drive planner (riskplan.driving.planners.RiskplanPlanner, the peers of riskplan.driving.peers) has

- ``name``;
- ``plan(scenario, t0, route, cycle, deliberate=False)`` -> :class:`PlanOutcome`: a Route starting at mission time
  ``t0`` from the scenario's start (None when it found none), the simulated time the plan is charged, and what it
  did; ``deliberate``: a fresh, longer search, for a planner that ``deliberates``;
- ``check(rows, scenario)`` -> :class:`RouteCheck`: whether the route ahead (dense rows) may be driven on the map of
  the moment, and if not, why (:class:`Refusal`);
- ``every_cycle``: replan every cycle (a costmap stack) rather than when the check fails;
- ``looks``: when no route may be driven, drive to a place that shows more (riskplan.driving.recovery);
- ``deliberates``: when the kept tree's best route is refused for its risk, it may search afresh, longer, where
  ``may_deliberate(scenario)`` says that search could find something new;
- ``replans``: False for a planner that plans once and drives that plan to its end unchecked;
- ``map_of(doc)``: the perceived scenario document as this planner uses it (a costmap stack drops unknown space,
  as nav2 does by default);
- ``use_disturbance_set(conformal)``: plan and check with a new set M from now on (what the planner built on the
  old one, such as a kept tree, is dropped).

The mission (riskplan.driving.loop) talks to its planner through these alone, as nav2's navigator talks to a
``nav2_core::GlobalPlanner``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


class Refusal(enum.Enum):
    """Why a route may not be driven (nav2's typed planner exceptions, as data)."""

    NONE = "none"                  # it may be driven
    MEETS_MAP = "meets_map"        # a nominal substep meets a seen rock or unseen space (a lethal cell)
    OVER_BUDGET = "over_budget"    # its predicted collision probability exceeds the risk budget


@dataclass(frozen=True)
class RouteCheck:
    """The verdict on a route ahead: ``ok``; ``collision_probability`` (predicted on the map; 1.0 when it meets
    the map); ``reason``, a sentence for the record ("" when ok); ``refusal``, the same as data."""

    ok: bool
    collision_probability: float
    reason: str
    refusal: Refusal = Refusal.NONE

    @classmethod
    def passed(cls, collision_probability: float) -> "RouteCheck":
        return cls(True, float(collision_probability), "", Refusal.NONE)

    @classmethod
    def refused(cls, refusal: Refusal, collision_probability: float, reason: str) -> "RouteCheck":
        return cls(False, float(collision_probability), reason, refusal)


@dataclass(frozen=True)
class PlanOutcome:
    """A planner's answer: ``route`` (a riskplan.driving.route.Route from t0; None: nothing to drive),
    ``charged_s`` (simulated planning time, s), ``wall_s`` (measured, s) and ``info`` (status,
    collision_probability, iterations, warm, refined, why: the record's plan_info)."""

    route: object | None
    charged_s: float
    wall_s: float
    info: dict = field(default_factory=dict)


@runtime_checkable
class DrivePlanner(Protocol):
    """The planner of a drive (module docstring)."""

    name: str
    every_cycle: bool
    looks: bool
    deliberates: bool
    replans: bool

    def plan(self, scenario, t0: float, route, cycle: int, deliberate: bool = False) -> PlanOutcome: ...

    def check(self, rows: np.ndarray, scenario) -> RouteCheck: ...

    def map_of(self, doc: dict) -> dict: ...

    def use_disturbance_set(self, conformal) -> None: ...


__all__ = ["DrivePlanner", "PlanOutcome", "Refusal", "RouteCheck"]
