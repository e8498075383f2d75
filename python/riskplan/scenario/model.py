"""The `Scenario` description and its obstacles.

Units: metres for positions and lengths, radians for headings, metres per
second and radians per second for the velocity part of a state
``[x, y, theta, v_x, omega]``. Arrays held by a scenario are read-only.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Optional, Union

import numpy as np

from riskplan import _core
from riskplan.angles import wrap_angle


#: What an obstacle of a scenario stands for (the file format's optional ``kind``, "rock" when absent). A plan of a
#: scenario plans around every kind alike; a drive prices unknown space per metre instead (the freespace
#: assumption: riskplan.planning.problem.build_problem's ``unknown="priced"``) and commits only seen-free space.
OBSTACLE_KINDS = {
    "rock": "a mapped or detected obstacle: rock, wall, anything solid (the default)",
    "unknown": "space no capture saw (riskplan.perception.visibility): kept out as if solid by a plan, priced per "
               "metre by a drive's route, never entered by what a drive commits",
}
DEFAULT_KIND = "rock"


def core_shape(obstacle: dict):
    """The core's shape (``_core.Circle`` or ``_core.ConvexPolygon``) of an obstacle in the file format
    (``{"circle": {"center", "radius"}}`` or ``{"polygon": [[x, y], ...]}``, metres)."""
    if "circle" in obstacle:
        return _core.Circle(np.asarray(obstacle["circle"]["center"], dtype=float), float(obstacle["circle"]["radius"]))
    return _core.ConvexPolygon([np.asarray(v, dtype=float) for v in obstacle["polygon"]])


def _with_kind(d: dict, kind: str) -> dict:
    return d if kind == DEFAULT_KIND else {**d, "kind": kind}


@dataclass(frozen=True)
class CircleObstacle:
    """A disc obstacle: ``center`` (2,) m, ``radius`` m, boundary uncertainty ``sigma`` m, ``kind`` (OBSTACLE_KINDS)."""

    center: np.ndarray
    radius: float
    sigma: float
    kind: str = DEFAULT_KIND

    def to_core_shape(self) -> "_core.Circle":
        return _core.Circle(self.center, self.radius)

    def to_core(self) -> "_core.Obstacle":
        return _core.Obstacle(self.to_core_shape(), self.sigma)

    def to_dict(self) -> dict:
        return _with_kind({"circle": {"center": self.center.tolist(), "radius": self.radius}, "sigma": self.sigma},
                          self.kind)


@dataclass(frozen=True)
class PolygonObstacle:
    """A convex polygon obstacle: ``vertices`` (n, 2) m counter-clockwise, ``sigma`` m, ``kind`` (OBSTACLE_KINDS)."""

    vertices: np.ndarray
    sigma: float
    kind: str = DEFAULT_KIND

    def to_core_shape(self) -> "_core.ConvexPolygon":
        return _core.ConvexPolygon(list(self.vertices))

    def to_core(self) -> "_core.Obstacle":
        return _core.Obstacle(self.to_core_shape(), self.sigma)

    def to_dict(self) -> dict:
        return _with_kind({"polygon": self.vertices.tolist(), "sigma": self.sigma}, self.kind)


Obstacle = Union[CircleObstacle, PolygonObstacle]


def _points(points) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim == 1 and p.shape[0] >= 2:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"points: expected shape (N, 2) (or (N, >=2) states), got {p.shape}")
    return np.ascontiguousarray(p[:, :2])


@dataclass(frozen=True)
class Scenario:
    """A validated planning problem. Build it with :func:`riskplan.load_scenario`.

    Attributes:
        name: scenario name.
        workspace: (2,) extents width, height (m); the rover centre stays in [r, width - r] x [r, height - r].
        robot_radius: rover disc radius r (m).
        start, goal: (5,) states [x, y, theta, v_x, omega].
        goal_tolerance_position: goal region radius around goal[:2] (m).
        goal_tolerance_heading: optional heading tolerance (rad); None means any heading.
        obstacles: the obstacles, in file order.
        source: where the scenario came from (a path or "<dict>").
    """

    name: str
    workspace: np.ndarray
    robot_radius: float
    start: np.ndarray
    goal: np.ndarray
    goal_tolerance_position: float
    goal_tolerance_heading: Optional[float]
    obstacles: tuple
    source: str = field(default="<dict>", compare=False)
    description: str = field(default="", compare=False)

    # -- the C++ views, built once ------------------------------------------------
    @cached_property
    def field(self) -> "_core.ObstacleField":
        """The C++ obstacle field (risk and distance queries)."""
        return _core.ObstacleField([o.to_core() for o in self.obstacles], self.robot_radius)

    @cached_property
    def seen(self) -> "Scenario":
        """This scenario without its obstacles of kind unknown: what has been seen (itself when it has none)."""
        if not any(o.kind == "unknown" for o in self.obstacles):
            return self
        return replace(self, obstacles=tuple(o for o in self.obstacles if o.kind != "unknown"))

    @property
    def unknown_shapes(self) -> list:
        """The core shapes (``_core.ConvexPolygon`` / ``_core.Circle``) of the obstacles of kind unknown."""
        return [o.to_core_shape() for o in self.obstacles if o.kind == "unknown"]

    @cached_property
    def checker(self) -> "_core.FootprintChecker":
        """The FCL footprint checker (hard validity)."""
        return _core.FootprintChecker(self.field, self.workspace)

    # -- fields over (N, 2) points --------------------------------------------------
    def sdf(self, points, per_obstacle: bool = False) -> np.ndarray:
        """Signed clearance d_i(p) = sdf_i(p) - r of the rover disc centred at each point (m).

        ``points`` (N, 2) (extra columns, e.g. full states, are ignored). Returns
        (N,) with the minimum over obstacles, or (N, n) per obstacle.
        """
        p = _points(points)
        return np.asarray(self.field.clearances(p) if per_obstacle else self.field.min_clearance(p))

    def risk_map(self, points) -> np.ndarray:
        """RiskMap(p) = 1 - prod_i (1 - exp(-d_i^2 / 2 sigma_i^2)), shape (N,), in [0, 1]."""
        return np.asarray(self.field.risk_map(_points(points)))

    def risk_sdf(self, points, alpha: float) -> np.ndarray:
        """RiskSDF(p) = min_i (d_i(p) - kappa(alpha) sigma_i), shape (N,) (m)."""
        return np.asarray(self.field.risk_sdf(_points(points), float(alpha)))

    def in_collision(self, points) -> np.ndarray:
        """FCL footprint check per point: True where the rover disc touches an obstacle, (N,) bool."""
        return np.asarray(self.checker.in_collision(_points(points)), dtype=bool)

    def in_goal(self, state) -> bool:
        """Whether a state [x, y, theta, ...] is in the goal region: within goal_tolerance_position of the goal's
        position and, when the scenario sets one, within goal_tolerance_heading of its heading (wrapped)."""
        s = np.asarray(state, dtype=float)
        if np.hypot(*(s[:2] - self.goal[:2])) > self.goal_tolerance_position:
            return False
        if self.goal_tolerance_heading is None:
            return True
        return abs(wrap_angle(s[2] - self.goal[2])) <= self.goal_tolerance_heading

    def is_valid(self, points) -> np.ndarray:
        """Inside the workspace bounds and collision-free, (N,) bool."""
        return np.asarray(self.checker.is_valid(_points(points)), dtype=bool)

    @property
    def kinds(self) -> tuple:
        """The kind of each obstacle (OBSTACLE_KINDS), in file order."""
        return tuple(o.kind for o in self.obstacles)

    def of_kind(self, kind: str) -> np.ndarray:
        """Indices (k,) of the obstacles of that kind."""
        return np.array([i for i, o in enumerate(self.obstacles) if o.kind == kind], dtype=int)

    @property
    def sigmas(self) -> np.ndarray:
        """(n,) boundary uncertainty of each obstacle (m)."""
        return np.array([o.sigma for o in self.obstacles], dtype=float)

    def to_dict(self) -> dict:
        """The scenario in the file format (round-trips through :func:`scenario_from_dict`)."""
        tol = {"position": self.goal_tolerance_position}
        if self.goal_tolerance_heading is not None:
            tol["heading"] = self.goal_tolerance_heading
        d = {
            "name": self.name,
            "workspace": self.workspace.tolist(),
            "robot": {"radius": self.robot_radius},
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "goal_tolerance": tol,
            "obstacles": [o.to_dict() for o in self.obstacles],
        }
        if self.description:
            d["description"] = self.description
        return d

    def summary(self) -> str:
        """A few human-readable lines."""
        n_c = sum(isinstance(o, CircleObstacle) for o in self.obstacles)
        lines = [
            f"scenario  {self.name}  ({self.source})",
            f"workspace {self.workspace[0]:g} x {self.workspace[1]:g} m, rover radius {self.robot_radius:g} m",
            f"start     {np.array2string(self.start, precision=3)}",
            f"goal      {np.array2string(self.goal, precision=3)}  (tolerance {self.goal_tolerance_position:g} m"
            + (f", {self.goal_tolerance_heading:g} rad)" if self.goal_tolerance_heading is not None else ")"),
            f"obstacles {len(self.obstacles)} ({n_c} circles, {len(self.obstacles) - n_c} polygons), "
            f"sigma {self.sigmas.min():.3g}..{self.sigmas.max():.3g} m"
            + (f"; {len(self.of_kind('unknown'))} of unknown space" if len(self.of_kind("unknown")) else "")
            if self.obstacles else "obstacles 0",
        ]
        pts = np.stack([self.start[:2], self.goal[:2]])
        risk = self.risk_map(pts)
        clear = self.sdf(pts)
        lines.append(f"start risk {risk[0]:.3g}, clearance {clear[0]:.3g} m; goal risk {risk[1]:.3g}, clearance {clear[1]:.3g} m")
        return "\n".join(lines)


__all__ = ["DEFAULT_KIND", "OBSTACLE_KINDS", "CircleObstacle", "PolygonObstacle", "Obstacle", "Scenario"]
