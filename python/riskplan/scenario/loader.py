"""Loading and validating scenario files (YAML).

The format (keys are exactly these; ``description`` is optional)::

    name: paper-like
    description: free text            # optional
    workspace: [6.0, 4.0]             # width, height (m)
    robot: {radius: 0.2}              # rover disc radius r (m)
    start: [0.5, 2.0, 0.0, 0.0, 0.0]  # x, y (m), theta (rad), v_x (m/s), omega (rad/s)
    goal:  [5.5, 2.0, 0.0, 0.0, 0.0]
    goal_tolerance: {position: 0.2}   # m; optional heading (rad)
    obstacles:
      - {circle: {center: [3.0, 2.6], radius: 0.4}, sigma: 0.3}
      - {polygon: [[1.0, 0.5], [1.8, 0.5], [1.8, 1.1], [1.0, 1.1]], sigma: 0.05}
      - {polygon: [[4.0, 0.2], [4.5, 0.2], [4.5, 0.8]], sigma: 0.05, kind: unknown}   # optional kind

``kind`` (optional, default ``rock``) says what an obstacle stands for:
``rock`` (a mapped or detected obstacle) or ``unknown`` (space no capture saw,
which perception writes); every kind is planned around alike.

Every problem raises :class:`riskplan.errors.ScenarioError` naming the file,
the key (``obstacles[1].polygon``) and the problem.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from riskplan import _core
from riskplan.errors import RiskplanError, ScenarioError
from riskplan.files import read_text
from riskplan.arrays import frozen
from riskplan.scenario.model import DEFAULT_KIND, OBSTACLE_KINDS, CircleObstacle, PolygonObstacle, Scenario

_TOP_REQUIRED = ("name", "workspace", "robot", "start", "goal", "goal_tolerance", "obstacles")
_TOP_OPTIONAL = ("description",)


def bundled_scenarios() -> dict[str, Path]:
    """The scenarios shipped with riskplan, by name (file stem)."""
    folder = resources.files("riskplan") / "scenarios"
    return {Path(str(p)).stem: Path(str(p)) for p in folder.iterdir() if str(p).endswith(".yaml")}


def resolve_scenario_path(path_or_name) -> Path:
    """A path as given, or the bundled scenario of that name."""
    p = Path(path_or_name)
    if p.exists():
        return p
    bundled = bundled_scenarios()
    if str(path_or_name) in bundled:
        return bundled[str(path_or_name)]
    raise ScenarioError(str(path_or_name), "", f"no such file, and no bundled scenario of that name "
                        f"(bundled: {', '.join(sorted(bundled))})")


def load_scenario(path_or_name) -> Scenario:
    """Read and validate a scenario file, or a bundled scenario by name (e.g. ``"paper"``)."""
    path = resolve_scenario_path(path_or_name)
    source = str(path)
    try:
        text = read_text(path, "scenario file")
    except RiskplanError as e:
        raise ScenarioError(source, "", str(e).removeprefix(f"{source}: ")) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e)
        raise ScenarioError(source, "", f"YAML syntax error: {where}{problem}") from None
    return scenario_from_dict(data, source=source)


class _Reader:
    """Typed field access that reports the file and key of any problem."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, problem: str):
        raise ScenarioError(self.source, key, problem)

    def mapping(self, value: Any, key: str, required: tuple, optional: tuple = ()) -> dict:
        if not isinstance(value, dict):
            self.fail(key or "(top level)", f"expected a mapping, got {_kind(value)}")
        for k in value:
            if k not in required and k not in optional:
                allowed = ", ".join(required + optional)
                self.fail(_join(key, str(k)), f"unknown key (allowed here: {allowed})")
        for k in required:
            if k not in value:
                self.fail(_join(key, k), "missing required key")
        return value

    def number(self, value: Any, key: str, positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"expected a number, got {_kind(value)}")
        try:
            x = float(value)
        except OverflowError:
            self.fail(key, f"out of range, got an integer of {len(str(abs(value)))} digits")
        if not math.isfinite(x):
            self.fail(key, f"must be finite, got {value}")
        if positive and x <= 0.0:
            self.fail(key, f"must be > 0, got {value:g}")
        return x

    def vector(self, value: Any, key: str, length: int) -> np.ndarray:
        if not isinstance(value, (list, tuple)):
            self.fail(key, f"expected a list of {length} numbers, got {_kind(value)}")
        if len(value) != length:
            self.fail(key, f"expected {length} numbers, got {len(value)}")
        return np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            self.fail(key, f"expected a non-empty string, got {_kind(value)}")
        return value


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    return {dict: "a mapping", list: "a list", str: "a string", bool: "a boolean"}.get(
        type(value), f"a {type(value).__name__}")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _obstacle(r: _Reader, raw: Any, key: str):
    if not isinstance(raw, dict):
        r.fail(key, f"expected a mapping with 'circle' or 'polygon' and 'sigma', got {_kind(raw)}")
    shapes = [k for k in ("circle", "polygon") if k in raw]
    if len(shapes) != 1:
        for k in raw:
            if k not in ("circle", "polygon", "sigma", "kind"):
                r.fail(_join(key, str(k)), "unknown key (allowed here: circle, polygon, sigma, kind)")
        r.fail(key, "needs exactly one of 'circle' or 'polygon'" if not shapes else
               "has both 'circle' and 'polygon'; give one")
    r.mapping(raw, key, required=(shapes[0], "sigma"), optional=("kind",))
    sigma = r.number(raw["sigma"], _join(key, "sigma"), positive=True)
    kind = raw.get("kind", DEFAULT_KIND)
    if not isinstance(kind, str) or kind not in OBSTACLE_KINDS:
        r.fail(_join(key, "kind"), f"expected one of {', '.join(OBSTACLE_KINDS)}, got {kind!r}")
    if shapes[0] == "circle":
        c = r.mapping(raw["circle"], _join(key, "circle"), required=("center", "radius"))
        center = r.vector(c["center"], _join(key, "circle.center"), 2)
        radius = r.number(c["radius"], _join(key, "circle.radius"), positive=True)
        return CircleObstacle(frozen(center), radius, sigma, kind)
    pkey = _join(key, "polygon")
    verts_raw = raw["polygon"]
    if not isinstance(verts_raw, (list, tuple)):
        r.fail(pkey, f"expected a list of [x, y] vertices, got {_kind(verts_raw)}")
    if len(verts_raw) < 3:
        r.fail(pkey, f"a polygon needs at least 3 vertices, got {len(verts_raw)}")
    verts = np.array([r.vector(v, f"{pkey}[{i}]", 2) for i, v in enumerate(verts_raw)])
    problem = _core.convex_polygon_problem(list(verts))
    if problem:
        r.fail(pkey, problem)
    area2 = float(np.sum(verts[:, 0] * np.roll(verts[:, 1], -1) - np.roll(verts[:, 0], -1) * verts[:, 1]))
    if area2 < 0:
        verts = verts[::-1]
    return PolygonObstacle(frozen(verts), sigma, kind)


def scenario_from_dict(data: Any, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a dict in the file format (see the module docstring)."""
    r = _Reader(source)
    r.mapping(data, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    name = r.string(data["name"], "name")
    description = r.string(data["description"], "description") if "description" in data else ""
    workspace = r.vector(data["workspace"], "workspace", 2)
    for i, w in enumerate(workspace):
        if w <= 0:
            r.fail(f"workspace[{i}]", f"must be > 0, got {w:g}")
    robot = r.mapping(data["robot"], "robot", ("radius",))
    radius = r.number(robot["radius"], "robot.radius", positive=True)
    if 2 * radius >= workspace.min():
        r.fail("robot.radius", f"the rover ({2 * radius:g} m across) does not fit in the workspace")
    start = r.vector(data["start"], "start", 5)
    goal = r.vector(data["goal"], "goal", 5)
    tol = r.mapping(data["goal_tolerance"], "goal_tolerance", ("position",), ("heading",))
    tol_pos = r.number(tol["position"], "goal_tolerance.position", positive=True)
    tol_head: Optional[float] = None
    if "heading" in tol:
        tol_head = r.number(tol["heading"], "goal_tolerance.heading", positive=True)
    obstacles_raw = data["obstacles"]
    if obstacles_raw is None:
        obstacles_raw = []
    if not isinstance(obstacles_raw, list):
        r.fail("obstacles", f"expected a list, got {_kind(obstacles_raw)}")
    obstacles = tuple(_obstacle(r, o, f"obstacles[{i}]") for i, o in enumerate(obstacles_raw))

    scenario = Scenario(
        name=name, workspace=frozen(workspace), robot_radius=radius, start=frozen(start),
        goal=frozen(goal), goal_tolerance_position=tol_pos, goal_tolerance_heading=tol_head,
        obstacles=obstacles, source=source, description=description,
    )
    for key, state in (("start", start), ("goal", goal)):
        x, y = state[:2]
        width, height = workspace
        if not (radius <= x <= width - radius and radius <= y <= height - radius):
            r.fail(key, f"position ({x:g}, {y:g}) is outside the workspace: the rover centre must stay in "
                        f"[{radius:g}, {width - radius:g}] x [{radius:g}, {height - radius:g}] m")
        if obstacles:
            d = scenario.sdf(state[None, :2], per_obstacle=True)[0]
            hit = int(np.argmin(d))
            if d[hit] <= 0.0:
                r.fail(key, f"position ({x:g}, {y:g}) is in collision with obstacles[{hit}] "
                            f"(rover disc overlaps it by {-d[hit]:.3g} m)")
    return scenario
