"""A drive's state, split by how it changes: what is fixed for the mission (:class:`DriveSetup`), what each cycle
moves on (:class:`DriveState`), what the mission has recorded so far (:class:`Trace`), and one cycle's record
(:class:`CycleRecord`, a row of drive.json's ``cycles``, riskplan.driving.record).

Units: seconds of mission time, metres, radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from riskplan.driving.decision import Reason

#: a cycle record's commit_end when the committed prefix was not checked (a planner that drives blind)
UNCHECKED = "unchecked"

#: plan_status values of a cycle record
PLAN_STATUSES = ("none", "kept", "replanned", "view", "stopping")


@dataclass(frozen=True)
class DriveSetup:
    """What is fixed for one mission: the options, the seed, the scenario the rover was given (``base``), the
    drawn world as a scenario document, the model, the planner (riskplan.driving.interface.DrivePlanner), the
    perception options and the model step ``dt`` (s)."""

    options: object
    seed: int
    base: object
    world_doc: dict
    model: object
    planner: object
    perception: object
    dt: float


@dataclass
class DriveState:
    """What the loop moves on each cycle: the true world (fixed unless a test or a what-if changes it,
    riskplan.driving.loop.Mission.set_world), the rover, the route it drives and where it leads (``route_goal``:
    "goal" or "view"), the mission time ``t``, cycles in a row without a plan and whether the last were over the
    risk budget, the status, whether the planner drives blind (it never replans), why the rover is stopping for
    good (a status, "" for none) and whether the ground has changed yet."""

    world: object
    rover: object
    route: object = None
    route_goal: str = "goal"
    t: float = 0.0
    no_plan: int = 0
    over_budget: bool = False
    status: str = "timeout"
    driven_blind: bool = False
    stop_reason: str = ""
    route_unknown_m: float = 0.0  # m of the route adopted last that crossed unseen space (its optimistic tail)
    dead_end: str = ""          # why the last dead-end test found no way (riskplan.driving.recovery.dead_end)
    terrain_changed: bool = False

    @property
    def moving(self) -> bool:
        """Whether a route lies ahead of the rover."""
        return self.route is not None and self.route.t_end > self.t + 1e-9


@dataclass
class Trace:
    """What the mission has recorded: captures, cycle records, adopted plans, the map of each cycle, the true and
    believed paths ([t, x, y, theta, v_x, omega] rows) and the path flips counted."""

    captures: list = field(default_factory=list)
    cycles: list = field(default_factory=list)
    plans: list = field(default_factory=list)
    maps: list = field(default_factory=list)
    true_path: list = field(default_factory=list)
    believed_path: list = field(default_factory=list)
    flips: int = 0
    optimism: dict = field(default_factory=lambda: {"optimistic_plans": 0, "optimistic_blocked": 0,
                                                    "optimistic_blocked_prior": 0.0})


#: record keys written only when set (None: absent from the row)
_WHEN_SET = ("plan_info", "terrain_change", "collided_at", "terrain_shift", "model_update")


@dataclass
class CycleRecord:
    """One cycle (drive.json's ``cycles`` rows, riskplan.driving.record): its number and time, the true and
    believed poses, whether and why it replanned (``reason``; ``reason_text`` the record's sentence), the plan's
    status (PLAN_STATUSES), whether the rover waited for a plan or took a path flip, the simulated time charged,
    the route ahead's predicted collision probability, the planner's info, the committed end, the measured
    latencies, and the events of the cycle (a terrain change, a collision, a terrain shift, a model update)."""

    cycle: int
    t: float
    true_pose: list
    believed_pose: list
    replanned: bool = False
    deliberated: bool = False
    reason: Reason | None = None
    reason_text: str = ""
    plan_status: str = "none"
    waited: bool = False
    flip: bool = False
    charged_s: float = 0.0
    predicted_collision_probability: float | None = None
    plan_info: dict | None = None
    commit_end: dict | str | None = UNCHECKED
    latency: dict = field(default_factory=dict)
    terrain_change: str | None = None
    collided_at: float | None = None
    terrain_shift: dict | None = None
    model_update: dict | None = None

    def set_reason(self, reason: Reason | None, check=None) -> None:
        """The cycle's reason to replan; the record's sentence is the check's own for a refused route."""
        self.reason = reason
        if reason is None:
            self.reason_text = ""
        else:
            self.reason_text = check.reason if reason is Reason.ROUTE_REFUSED else reason.value

    def to_dict(self) -> dict:
        """The drive.json row (riskplan.driving.record's module docstring names its keys)."""
        out = {"cycle": self.cycle, "t": self.t, "true_pose": self.true_pose, "believed_pose": self.believed_pose,
               "replanned": self.replanned, "deliberated": self.deliberated, "reason": self.reason_text,
               "plan_status": self.plan_status, "waited": self.waited, "flip": self.flip,
               "charged_s": self.charged_s,
               "predicted_collision_probability": self.predicted_collision_probability}
        if self.commit_end != UNCHECKED:
            out["commit_end"] = self.commit_end
        out["latency"] = self.latency
        out.update({k: getattr(self, k) for k in _WHEN_SET if getattr(self, k) is not None})
        return out


__all__ = ["CycleRecord", "DriveSetup", "DriveState", "PLAN_STATUSES", "Trace", "UNCHECKED"]
