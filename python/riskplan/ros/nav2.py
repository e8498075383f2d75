"""What a nav2 ``ComputePathToPose``-style action server needs from riskplan,
without rclpy: the result's error codes, the request checks that decide
them, and the path as poses. A node wraps :func:`compute_path_to_pose`
(docs/ros.md has the example); rclpy is not installable from the package
registries this project builds from, so no node ships.

Error codes are those of ``nav2_msgs/action/ComputePathToPose`` (Humble to
Jazzy): the request checks give START_OUTSIDE_MAP, GOAL_OUTSIDE_MAP,
START_OCCUPIED and GOAL_OCCUPIED; a plan's status maps by
:data:`STATUS_ERROR_CODES`, where "no_solution" is TIMEOUT when AO-RRT used
its whole time budget and NO_VALID_PATH when it ran out of iterations.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from riskplan.scenario.model import Scenario


class ComputePathToPoseError(IntEnum):
    """``nav2_msgs/action/ComputePathToPose`` result error codes."""

    NONE = 0
    UNKNOWN = 200
    INVALID_PLANNER = 201
    TF_ERROR = 202
    START_OUTSIDE_MAP = 203
    GOAL_OUTSIDE_MAP = 204
    START_OCCUPIED = 205
    GOAL_OCCUPIED = 206
    TIMEOUT = 207
    NO_VALID_PATH = 208


E = ComputePathToPoseError

#: PlanResult.status -> error code. "no_solution" is refined by :func:`error_code` (TIMEOUT or NO_VALID_PATH);
#: "cancelled" (Ctrl-C or a cancelled goal) is UNKNOWN: the action server reports the goal as canceled.
STATUS_ERROR_CODES = {
    "refined_scp": E.NONE,
    "refined_ipopt": E.NONE,
    "aorrt_only": E.NONE,
    "fallback_aorrt": E.NONE,  # the AO-RRT trajectory, valid and in the goal region: a path
    "no_solution": E.NO_VALID_PATH,
    "over_risk_budget": E.NO_VALID_PATH,  # a path, but not one to drive: its predicted collision probability
    "cancelled": E.UNKNOWN,
}


def error_code(result) -> tuple[ComputePathToPoseError, str]:
    """(code, error_msg) of a :class:`riskplan.end_to_end.PlanResult`."""
    if result.status not in STATUS_ERROR_CODES:
        return E.UNKNOWN, f"unknown plan status {result.status!r}"
    code = STATUS_ERROR_CODES[result.status]
    if result.status == "no_solution":
        first = result.stages["aorrt"]
        limit, used = float(first.options["time_limit"]), float(first.timings["total_s"])
        if used >= 0.99 * limit:
            return E.TIMEOUT, f"no path within the {limit:g} s planning budget ({first.stats['iterations']} iterations)"
        return E.NO_VALID_PATH, f"no path within {first.stats['iterations']} iterations"
    if result.status == "cancelled":
        return code, "planning was cancelled"
    if result.status == "over_risk_budget":
        return code, (f"the best path's predicted collision probability "
                      f"{result.final.metrics['collision_probability']:.3g} exceeds the risk budget "
                      f"{result.risk_budget:g}")
    if result.status == "fallback_aorrt":
        return code, f"refinement failed, AO-RRT path returned: {result.refiner_error}"
    return code, ""


def request_error(scenario: Scenario, start, goal) -> tuple[ComputePathToPoseError, str]:
    """Check a request's start and goal (x, y[, theta]) against the map before planning: (code, message),
    (NONE, "") when both are usable. Outside means the rover disc leaves the workspace."""
    width, height = scenario.workspace
    r = scenario.robot_radius
    for name, p, outside, occupied in (("start", start, E.START_OUTSIDE_MAP, E.START_OCCUPIED),
                                       ("goal", goal, E.GOAL_OUTSIDE_MAP, E.GOAL_OCCUPIED)):
        x, y = float(p[0]), float(p[1])
        if not (math.isfinite(x) and math.isfinite(y) and r <= x <= width - r and r <= y <= height - r):
            return outside, f"{name} ({x:g}, {y:g}) m: the rover disc leaves the map [0, {width:g}] x [0, {height:g}] m"
        if bool(scenario.in_collision(np.array([[x, y]]))[0]):
            return occupied, f"{name} ({x:g}, {y:g}) m: the rover disc overlaps an obstacle"
    return E.NONE, ""


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Heading (rad) of a geometry_msgs/Quaternion (rotation about z, the rest ignored)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass(frozen=True)
class Nav2PathResult:
    """What the action result holds: ``poses`` (N, 3) [x, y, yaw] (m, m, rad) of the dense trajectory,
    ``times_s`` (N,) from the plan's start, ``planning_time_s``, ``error_code``, ``error_msg``, and the
    riskplan ``result`` (None when the request was refused before planning)."""

    error_code: ComputePathToPoseError
    error_msg: str
    poses: np.ndarray
    times_s: np.ndarray
    planning_time_s: float
    result: object = None


def compute_path_to_pose(scenario: Scenario, start, goal, refiner: str = "scp", aorrt: dict | None = None,
                         refine: dict | None = None, model=None, conformal=None,
                         risk_budget: float | None = None) -> Nav2PathResult:
    """Plan from ``start`` to ``goal`` (x, y, theta; m, rad) on the map of ``scenario`` (its obstacles,
    workspace, rover and goal tolerance; its own start and goal are replaced), as a nav2 planner server would. A
    path over ``risk_budget`` (riskplan.planning.risk_budget, default 0.01) is refused with NO_VALID_PATH."""
    from riskplan.end_to_end import plan
    from riskplan.scenario import scenario_from_dict

    t0 = time.perf_counter()
    empty = np.zeros((0, 3))
    code, msg = request_error(scenario, start, goal)
    if code != E.NONE:
        return Nav2PathResult(code, msg, empty, np.zeros(0), time.perf_counter() - t0)
    doc = scenario.to_dict()
    doc["start"] = [float(start[0]), float(start[1]), float(start[2]), 0.0, 0.0]
    doc["goal"] = [float(goal[0]), float(goal[1]), float(goal[2]), 0.0, 0.0]
    request = scenario_from_dict(doc, source=f"{scenario.source} (ComputePathToPose request)")
    from riskplan.planning.risk_budget import DEFAULT_RISK_BUDGET

    result = plan(request, refiner, model, conformal, aorrt=aorrt, refine=refine,
                  risk_budget=DEFAULT_RISK_BUDGET if risk_budget is None else risk_budget)
    code, msg = error_code(result)
    if not result.has_solution or result.status == "over_risk_budget":  # nothing a controller may follow
        return Nav2PathResult(code, msg, empty, np.zeros(0), time.perf_counter() - t0, result)
    dense = np.asarray(result.final.dense)
    return Nav2PathResult(code, msg, dense[:, 1:4].copy(), dense[:, 0].copy(), time.perf_counter() - t0, result)
