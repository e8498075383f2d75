"""A drive's result (:class:`DriveResult`), its statuses, and the summary drive.json carries
(riskplan.driving.record writes it).

Units: seconds, metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: how a mission ends
STATUSES = ("reached", "stopped_no_route", "stopped_budget", "stopped_terrain", "collided", "timeout", "interrupted")


@dataclass(frozen=True)
class DriveResult:
    """One mission. status (STATUSES); world (the drawn world, a scenario document); true_path (T, 6) [t, x, y,
    theta, v_x, omega] on the plant at the controller's rate (s, m, rad, m/s, rad/s); believed_path (T, 6) the
    state the rover believed it was in, likewise; cycles (per cycle records, riskplan.driving.state.CycleRecord
    as dicts); plans (every route adopted: {"t", "goal" ("goal" or "view"), "dense" (N, 6)}); captures
    (riskplan.driving.sensing.Capture, in order); maps (the scenario document each cycle planned on); summary
    (:func:`summarise`); options (as dict); seed; planner (its name)."""

    status: str
    world: dict
    true_path: np.ndarray
    believed_path: np.ndarray
    cycles: tuple
    plans: tuple
    captures: tuple = field(repr=False)
    maps: tuple = field(repr=False)
    summary: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict, repr=False)
    seed: int = 0
    planner: str = "riskplan"

    @property
    def final_map(self) -> dict:
        return self.maps[-1] if self.maps else {}


def latency(values) -> dict:
    """p50 and p99 (s) of measured or charged latencies; None for both when there are none."""
    return {"p50": _percentile(values, 50), "p99": _percentile(values, 99), "n": len(values)}


def _percentile(values, q) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


def summarise(status: str, t: float, true_path: np.ndarray, goal_error_m: float, records, flips: int,
              captures: int, terrain: str, adaptation: dict | None) -> dict:
    """The summary of a mission (riskplan.driving.record names the keys): ``records`` its CycleRecords,
    ``adaptation`` the online set's terrain_shift_t and coverage_of_M (None without one)."""
    moved = float(np.hypot(*np.diff(true_path[:, 1:3], axis=0).T).sum()) if len(true_path) > 1 else 0.0
    replans = [c for c in records if c.replanned]
    warm = [c for c in replans if (c.plan_info or {}).get("warm") and not c.deliberated]
    waited = [c for c in records if c.waited]
    # a wait while the route ahead still passed its check (by design none: such a replan comes in time or is
    # dropped); waits on a route the map invalidated, or with none to drive, are counted apart
    valid = [c for c in waited if c.reason is not None and c.reason.optional]
    adaptation = adaptation or {"terrain_shift_t": None, "coverage_of_M": None}
    return {
        "collisions": int(status == "collided"),
        "replans": len(replans),
        "time_to_goal_s": float(t) if status == "reached" else None,
        "distance_m": moved,
        "goal_error_m": float(goal_error_m),
        # measured on this machine (not part of what a seed determines)
        "replan_latency_s": latency([c.latency["replan_s"] for c in warm]),
        "plan_latency_s": latency([c.latency["plan_s"] for c in replans]),
        "deliberations": int(sum(c.deliberated for c in records)),
        "cycle_latency_s": latency([sum(c.latency.values()) for c in records]),
        # charged to the simulated clock (DrivePlanning.iteration_s, refine_s)
        "charged_latency_s": latency([c.charged_s for c in replans]),
        "waited_cycles": len(waited),
        "waited_cycles_plan_valid": len(valid),
        "path_flips": int(flips),
        "path_flips_per_10m": float(10.0 * flips / moved) if moved > 0 else 0.0,
        "cycles": len(records),
        "captures": int(captures),
        "terrain": terrain,
        **adaptation,
        "model_updates": int(sum(c.model_update is not None for c in records)),
        "predicted_collision_probability": [c.predicted_collision_probability for c in replans
                                            if c.plan_status in ("replanned", "view")],
    }


__all__ = ["DriveResult", "STATUSES", "latency", "summarise"]
