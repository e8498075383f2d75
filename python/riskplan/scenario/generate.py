"""Seeded random scenarios: cluttered fields of rocks with a mix of boundary
uncertainties, for testing planners and their defaults on maps nobody tuned
for.

    doc = generate_scenario(7, GeneratorOptions(density=0.12))
    scenario = scenario_from_dict(doc)

What a generated map guarantees:

- the same seed and options give the same map, on every machine (numpy's
  PCG64 generator, nothing else random);
- obstacles (circles and convex polygons) cover ``density`` of the workspace
  area, within one obstacle's area, unless ``max_attempts`` placements run
  out first (``metadata`` reports the density reached);
- every obstacle keeps the rover disc clear of the start and the goal by
  ``keep_out_m``, and obstacles do not overlap each other;
- the goal is reachable: on a grid of ``grid_m`` cells, the rover centre can
  move from start to goal through cells whose rover-disc clearance is at
  least ``passage_m`` (an obstacle that would cut the last such route is not
  placed).

Units: metres; sigma is each obstacle's boundary uncertainty, drawn from
``sigma_mix`` [(sigma, weight), ...].
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.option_table import OptionTable, option
from riskplan.scenario.outline import polygon_area


@dataclass(frozen=True)
class GeneratorOptions(OptionTable):
    table_name: ClassVar[str] = "scenario generator"
    table_error: ClassVar[type] = RiskplanError

    workspace: tuple = option((8.0, 6.0), "(0, inf)", "m", "width, height", length=2)
    robot_radius: float = option(0.2, "(0, inf)", "m", "rover disc radius")
    density: float = option(0.10, "[0, 0.5]", "-", "fraction of the workspace covered by obstacle footprints")
    sigma_mix: tuple = option(((0.02, 0.5), (0.05, 0.3), (0.1, 0.2)), "", "m, -",
                              "(sigma, relative weight) pairs each obstacle's sigma is drawn from")
    circle_fraction: float = option(0.5, "[0, 1]", "-", "share of circles; the rest are convex polygons (3-6 "
                                                        "vertices)")
    size: tuple = option((0.15, 0.5), "(0, inf)", "m", "obstacle radius / circumradius range (min, max)", length=2)
    keep_out_m: float = option(0.4, "(0, inf)", "m", "rover-disc clearance kept around start and goal")
    passage_m: float = option(0.05, "[0, inf)", "m", "clearance of the guaranteed start-goal route")
    grid_m: float = option(0.1, "(0, inf)", "m", "cell size of the route check")
    goal_tolerance_m: float = option(0.25, "(0, inf)", "m", "goal region radius")
    max_attempts: int = option(5000, "[1, 1000000000]", "-", "placements tried before the map is given as it is")

    def cross_checks(self):
        problems = []
        if not self.sigma_mix or any(len(p) != 2 or not p[0] > 0 or not p[1] > 0 for p in self.sigma_mix):
            problems.append(f"sigma_mix must be (sigma > 0, weight > 0) pairs, got {self.sigma_mix}")
        if not self.size[0] <= self.size[1]:
            problems.append(f"size must be (min, max) with 0 < min <= max (m), got {self.size}")
        return problems


def _polygon(rng, centre, radius):
    """A convex polygon of 3-6 vertices on a jittered circle, counter-clockwise, (n, 2)."""
    n = int(rng.integers(3, 7))
    angles = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    if gaps.max() >= np.pi:  # keep the centre inside: spread the angles evenly with jitter instead
        angles = np.arange(n) * 2 * np.pi / n + rng.uniform(0, 2 * np.pi / n)
    r = radius * rng.uniform(0.7, 1.0, n)
    pts = np.round(np.stack([centre[0] + r * np.cos(angles), centre[1] + r * np.sin(angles)], axis=1), 4)
    from scipy.spatial import ConvexHull

    return pts[ConvexHull(pts).vertices]  # the jitter can dent the ring: keep its hull (counter-clockwise in 2-D)


def _clearance_grid(field, width: float, height: float, cell: float):
    """(xs, ys, clearance (ny, nx)) of the rover disc at cell centres (m)."""
    xs = (np.arange(max(1, int(width / cell))) + 0.5) * cell
    ys = (np.arange(max(1, int(height / cell))) + 0.5) * cell
    X, Y = np.meshgrid(xs, ys)
    pts = np.ascontiguousarray(np.stack([X.ravel(), Y.ravel()], axis=1))
    return xs, ys, np.asarray(field.min_clearance(pts)).reshape(len(ys), len(xs))


def _connected(free: np.ndarray, a: tuple, b: tuple) -> bool:
    """4-connected route between cells a and b (row, col) through True cells."""
    if not free[a] or not free[b]:
        return False
    seen = np.zeros_like(free, dtype=bool)
    seen[a] = True
    todo = deque([a])
    while todo:
        r, c = todo.popleft()
        if (r, c) == b:
            return True
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if 0 <= nr < free.shape[0] and 0 <= nc < free.shape[1] and free[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                todo.append((nr, nc))
    return False


def _probe(obstacle: dict) -> np.ndarray:
    """Boundary points of a footprint, (n, 2): 32 around a circle; a polygon's vertices and edge midpoints."""
    if "circle" in obstacle:
        t = np.linspace(0.0, 2 * np.pi, 32, endpoint=False)
        c, r = np.asarray(obstacle["circle"]["center"]), obstacle["circle"]["radius"]
        return np.ascontiguousarray(c + r * np.stack([np.cos(t), np.sin(t)], axis=1))
    v = np.asarray(obstacle["polygon"], dtype=float)
    return np.ascontiguousarray(np.concatenate([v, 0.5 * (v + np.roll(v, -1, axis=0))]))


def _field(obstacles: list, robot_radius: float):
    from riskplan import _core
    from riskplan.scenario.model import core_shape

    return _core.ObstacleField([_core.Obstacle(core_shape(o), o["sigma"]) for o in obstacles], robot_radius)


def generate_scenario(seed: int, options: GeneratorOptions = GeneratorOptions()) -> dict:
    """A scenario document (the file format, see riskplan.scenario.loader) from ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise RiskplanError(f"scenario generator: seed must be an integer >= 0, got {seed!r}")
    o = options
    rng = np.random.default_rng(int(seed))
    width, height = map(float, o.workspace)
    r = o.robot_radius
    start = np.array([max(0.5, r + 0.05), height / 2])
    goal = np.array([width - max(0.5, r + 0.05), height / 2])
    sigmas = np.array([s for s, _ in o.sigma_mix], dtype=float)
    weights = np.array([w for _, w in o.sigma_mix], dtype=float)
    cell = o.grid_m

    def cell_of(p):
        return (min(int(p[1] / cell), int(height / cell) - 1), min(int(p[0] / cell), int(width / cell) - 1))

    obstacles, probes, covered, attempts = [], [], 0.0, 0
    target = o.density * width * height
    while covered < target and attempts < o.max_attempts:
        attempts += 1
        size = rng.uniform(*o.size)
        centre = rng.uniform([size, size], [width - size, height - size])
        sigma = float(rng.choice(sigmas, p=weights / weights.sum()))
        if rng.uniform() < o.circle_fraction:
            candidate = {"circle": {"center": [round(float(c), 4) for c in centre], "radius": round(float(size), 4)},
                         "sigma": sigma}
            area = math.pi * size ** 2
        else:
            poly = _polygon(rng, centre, size)
            candidate = {"polygon": poly.tolist(), "sigma": sigma}
            area = polygon_area(poly)
        try:
            trial = _field([candidate], r)
        except ValueError:  # a degenerate polygon (nearly collinear vertices): draw another
            continue
        ends = np.ascontiguousarray(np.stack([start, goal]))
        if np.min(np.asarray(trial.min_clearance(ends))) < o.keep_out_m:
            continue
        probe = _probe(candidate)
        if obstacles and (np.min(np.asarray(_field(obstacles, 1e-9).min_clearance(probe))) <= 0.0 or np.min(
                np.asarray(_field([candidate], 1e-9).min_clearance(np.concatenate(probes)))) <= 0.0):
            continue  # footprints overlap: one's boundary (or a vertex) lies in the other
        _, _, clear = _clearance_grid(_field(obstacles + [candidate], r), width, height, cell)
        if not _connected(clear >= o.passage_m, cell_of(start), cell_of(goal)):
            continue
        obstacles.append(candidate)
        probes.append(probe)
        covered += area
    doc = {
        "name": f"generated-{int(seed)}",
        "description": (f"generated (seed {int(seed)}): {len(obstacles)} obstacles covering "
                        f"{covered / (width * height):.3f} of the workspace (asked {o.density:g}); "
                        f"sigma mix {', '.join(f'{s:g} m x {w:g}' for s, w in o.sigma_mix)}"),
        "workspace": [width, height],
        "robot": {"radius": r},
        "start": [float(start[0]), float(start[1]), 0.0, 0.0, 0.0],
        "goal": [float(goal[0]), float(goal[1]), 0.0, 0.0, 0.0],
        "goal_tolerance": {"position": o.goal_tolerance_m},
        "obstacles": obstacles,
    }
    return doc


def obstacles_near_route(scenario, route, count: int, seed: int, offset_m=(0.25, 0.5), radius_m=(0.1, 0.2),
                         sigma_m: float = 0.05, keep_clear_m: float = 0.3) -> dict:
    """The scenario (file format) with ``count`` new circles near a route (T, >= 2) [x, y, ...] m: rocks the
    rover sees only once it is under way (the replanning benchmarks and tests). Each is centred a seeded
    random ``offset_m`` (m, from the route to the circle's edge) to either side of a random route point, of
    a random ``radius_m`` and boundary uncertainty ``sigma_m``, and keeps the rover disc ``keep_clear_m`` clear
    of the start, the goal and the other obstacles; a circle that cannot be placed in 50 tries is left out."""
    rng = np.random.default_rng(int(seed))
    doc = scenario.to_dict()
    p = np.asarray(route, dtype=float)[:, :2]
    r = scenario.robot_radius
    w, h = scenario.workspace
    placed = 0
    for _ in range(50 * max(count, 1)):
        if placed >= count:
            break
        i = int(rng.integers(1, max(2, len(p) - 1)))
        tangent = p[min(i + 1, len(p) - 1)] - p[max(i - 1, 0)]
        norm = np.hypot(*tangent)
        if norm < 1e-9:
            continue
        side = np.array([-tangent[1], tangent[0]]) / norm * rng.choice([-1.0, 1.0])
        radius = float(rng.uniform(*radius_m))
        centre = p[i] + side * (float(rng.uniform(*offset_m)) + radius)
        trial = _with_obstacle(doc, {"circle": {"center": centre.tolist(), "radius": radius}, "sigma": sigma_m})
        if trial is None or not (radius + r <= centre[0] <= w - radius - r and radius + r <= centre[1] <= h - radius - r):
            continue
        clear = trial.sdf(np.stack([trial.start[:2], trial.goal[:2]]), per_obstacle=True)[:, -1]
        others = trial.sdf(centre[None], per_obstacle=True)[0, :-1] + r - radius if len(doc["obstacles"]) else []
        if np.all(clear >= keep_clear_m) and np.all(np.asarray(others) >= keep_clear_m):
            doc = trial.to_dict()
            placed += 1
    return doc


def _with_obstacle(doc: dict, obstacle: dict):
    """The scenario of ``doc`` with one more obstacle, or None where it does not validate (start or goal inside)."""
    from riskplan.errors import ScenarioError
    from riskplan.scenario.loader import scenario_from_dict

    try:
        return scenario_from_dict({**doc, "obstacles": list(doc["obstacles"]) + [obstacle]}, source="<route>")
    except ScenarioError:
        return None
