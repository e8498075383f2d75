"""The perception pipeline: cloud -> ground plane -> obstacle points ->
clusters -> footprints -> sigma, and the space no capture saw -> a scenario
in the foundation's format (detected obstacles first, then the unknown-space
polygons of :mod:`riskplan.perception.visibility`).

Large clouds are voxel-downsampled first (documented): above ``max_points``
points, one point per ``voxel_m`` cube is kept (the first in each), the voxel
growing by 1.5x until the cloud fits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.option_table import OptionTable, option
from riskplan.perception.cloud_io import CloudError
from riskplan.perception.footprints import Footprint, cluster_points, fit_footprint
from riskplan.perception.ground import GroundPlane, fit_ground
from riskplan.perception.uncertainty import SigmaRule
from riskplan.perception.visibility import (UnknownSpaceOptions, Visibility, compute_visibility,
                                            unknown_regions)
from riskplan.scenario.outline import polygon_area, rounded_convex_polygon


@dataclass(frozen=True)
class PerceptionOptions(OptionTable):
    ground_inlier_m: float = option(0.04, "(0, inf)", "m", "RANSAC inlier band of the ground plane")
    max_tilt_deg: float = option(15.0, "[0, 90]", "deg", "steepest slope still called ground")
    ransac_iterations: int = option(200, "[1, 1000000]", "-", "RANSAC iterations")
    min_height_m: float = option(0.08, "[0, inf)", "m", "obstacle points: at least this high above the ground")
    max_height_m: float = option(2.5, "(0, inf)", "m", "and below this (overhangs, sky noise dropped)")
    cluster_eps_m: float = option(0.15, "(0, inf)", "m", "DBSCAN neighbourhood")
    cluster_min_points: int = option(15, "[1, 1000000]", "-", "DBSCAN core points")
    min_cluster_points: int = option(40, "[1, 1000000000]", "-", "smaller clusters are noise, not obstacles")
    circle_tol: float = option(0.7, "(0, inf)", "-", "circle when its RMS misfit <= this times the polygon's")
    max_vertices: int = option(10, "[3, 1000]", "-", "vertices of a polygon footprint")
    min_edge_m: float = option(0.05, "[0, inf)", "m", "shortest polygon edge")
    max_points: int = option(2_000_000, "[0, 1e12]", "-", "voxel-downsample above this many points (0: one fixed "
                                                         "voxel size)")
    voxel_m: float = option(0.02, "(0, inf)", "m", "the first voxel size tried")
    sigma_rule: SigmaRule = option(default_factory=SigmaRule, doc="how each obstacle's sigma is allocated")
    unknown: UnknownSpaceOptions = option(default_factory=UnknownSpaceOptions, doc="unseen space as obstacles")
    seed: int = option(0, "[0, inf)", "-", "seed of the RANSAC fit")

    def cross_checks(self):
        if not self.min_height_m < self.max_height_m:
            return [f"min_height_m ({self.min_height_m}) must be < max_height_m ({self.max_height_m})"]
        return []


@dataclass(frozen=True)
class PerceivedObstacle:
    footprint: Footprint
    sigma: float
    range_m: float
    density: float
    coverage: float

    def to_dict(self, exact: bool = False) -> dict:
        """The obstacle in the file format; metres and sigma rounded to 0.1 mm unless ``exact``."""
        f = self.footprint
        if f.kind == "circle":
            d = {"circle": {"center": [float(c) for c in f.center], "radius": float(f.radius)}, "sigma": self.sigma}
        else:
            d = {"polygon": [[float(a), float(b)] for a, b in f.vertices], "sigma": self.sigma}
        return d if exact else _rounded(d)


def _rounded(obstacle: dict) -> dict:
    """A file-format obstacle with its metres and sigma rounded to 4 decimals (0.1 mm)."""
    r = lambda v: round(float(v), 4)  # noqa: E731
    if "circle" in obstacle:
        shape = {"circle": {"center": [r(c) for c in obstacle["circle"]["center"]],
                            "radius": r(obstacle["circle"]["radius"])}}
    else:   # convex after the rounding too: the loader refuses a polygon rounding left just concave
        shape = {"polygon": rounded_convex_polygon(obstacle["polygon"], 4)}
    return {**shape, "sigma": r(obstacle["sigma"])}


@dataclass(frozen=True)
class PerceptionResult:
    obstacles: tuple
    ground: GroundPlane
    n_input: int
    n_used: int
    n_dropped_nonfinite: int
    n_obstacle_points: int
    voxel_m: float               # 0 when no downsampling was needed
    extent: np.ndarray           # (2, 2): xy min, xy max of the cloud (m)
    visibility: Visibility | None = None   # what each origin saw; None when unknown space is off
    unknown_options: UnknownSpaceOptions = UnknownSpaceOptions()
    sigma_rule: SigmaRule = SigmaRule()    # the rule that gave each sigma (its drift term joins in to_scenario_dict)

    def unknown_regions(self, workspace, start, goal, robot_radius: float) -> tuple:
        """Convex polygons (:class:`UnknownRegion`) covering what no capture saw in the workspace (width,
        height) m, clear of the rover disc at start and goal by ``keep_clear_m``; () when unknown space is off."""
        if self.visibility is None:
            return ()
        r = robot_radius + self.unknown_options.keep_clear_m
        keep_out = [(np.asarray(start, dtype=float)[:2], r), (np.asarray(goal, dtype=float)[:2], r)]
        return unknown_regions(self.visibility, workspace, keep_out, self.unknown_options)


def voxel_downsample(pts: np.ndarray, max_points: int, voxel: float, return_index: bool = False):
    """(points, voxel size used, 0 if none); with ``return_index`` also the indices (n,) of the points kept,
    the first point of each voxel."""
    index = np.arange(len(pts))
    v = 0.0
    if len(pts) > max_points:
        lo = pts.min(axis=0)

        def thin(v):
            k = np.floor((pts - lo) / v).astype(np.int64)
            span = k.max(axis=0) + 1
            key = (k[:, 0] * span[1] + k[:, 1]) * span[2] + k[:, 2]  # one int64 key per voxel: a 1-D unique
            _, first = np.unique(key, return_index=True)
            return np.sort(first)

        v = voxel
        index = thin(v)
        while max_points > 0 and len(index) > max_points:  # max_points <= 0: one fixed voxel size
            v *= 1.5
            index = thin(v)
    return (pts[index], v, index) if return_index else (pts[index], v)


def perceive(points: np.ndarray, origin, options: PerceptionOptions = PerceptionOptions(),
             dropped_nonfinite: int = 0, capture=None) -> PerceptionResult:
    """Obstacles with sigma from a cloud (N, 3) seen from sensor `origin`: (3,) or, for merged
    captures, (k, 3) origins in metres (the range of an obstacle is to its nearest origin).

    ``capture`` (N,) int: the origin each point came from, where it is known; it lets the unknown space weigh
    each return by its own capture's range noise (riskplan.perception.visibility). A single origin implies it."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise CloudError(f"cloud: expected a non-empty N x 3 array, got shape {pts.shape}")
    origins = np.atleast_2d(np.asarray(origin, dtype=float))
    if origins.shape[1] != 3:
        raise CloudError(f"sensor origin: expected x, y, z (m), got {origins.shape[1]} values")
    if capture is None and len(origins) == 1:
        capture = np.zeros(len(pts), dtype=int)
    if capture is not None:
        capture = np.asarray(capture)
        if capture.shape != (len(pts),) or not np.issubdtype(capture.dtype, np.integer) or (
                len(capture) and (capture.min() < 0 or capture.max() >= len(origins))):
            raise CloudError(f"capture: expected {len(pts)} integer origin indices in [0, {len(origins) - 1}], "
                             f"got shape {capture.shape}, dtype {capture.dtype}")
    n_input = len(pts)
    pts, voxel, kept = voxel_downsample(pts, options.max_points, options.voxel_m, return_index=True)
    capture = capture[kept] if capture is not None else None
    ground = fit_ground(pts, options.ground_inlier_m, options.max_tilt_deg, options.ransac_iterations, options.seed)
    if ground is None:
        raise CloudError("cloud: no ground plane found (no roughly horizontal surface within "
                         f"{options.max_tilt_deg:g} degrees)")
    h = ground.height(pts)
    obst = pts[(h > options.min_height_m) & (h < options.max_height_m)]
    # thin to one point per 2 cm voxel before clustering: near-range returns are
    # very dense, and DBSCAN's cost grows with neighbours per point
    obst, _ = voxel_downsample(obst, 0, 0.02) if len(obst) else (obst, 0.0)
    labels = cluster_points(obst[:, :2], options.cluster_eps_m, options.cluster_min_points)
    rule = options.sigma_rule
    found = []
    for lab in sorted(set(labels.tolist()) - {-1}):
        cpts = obst[labels == lab]
        if len(cpts) < options.min_cluster_points:
            continue
        fp = fit_footprint(cpts, options.circle_tol, options.max_vertices, options.min_edge_m)
        if fp is None:
            continue
        area = np.pi * fp.radius ** 2 if fp.kind == "circle" else polygon_area(fp.vertices)
        density = len(cpts) / max(area, 1e-4)
        rng_m = float(np.min(np.linalg.norm(origins[:, :2] - fp.center, axis=1)))
        cov = rule.coverage(cpts[:, :2], fp.center)
        sigma = rule.sigma(rng_m, density, fp.fit_residual, cov, fp.radius)
        found.append(PerceivedObstacle(fp, sigma, rng_m, float(density), cov))
    visibility = None
    if options.unknown.enabled:
        below = h < options.max_height_m
        visibility = compute_visibility(pts[below, :2], origins[:, :2], [o.footprint for o in found], options.unknown,
                                        on_obstacle=h[below] > options.min_height_m,
                                        capture=None if capture is None else capture[below],
                                        depth_noise_per_m2=rule.k_range)
    return PerceptionResult(tuple(found), ground, n_input, len(pts), dropped_nonfinite, len(obst), voxel,
                            np.array([pts[:, :2].min(axis=0), pts[:, :2].max(axis=0)]), visibility, options.unknown,
                            options.sigma_rule)


def to_scenario_dict(result: PerceptionResult, name: str, start, goal, robot_radius: float = 0.2,
                     workspace=None, goal_tolerance: float = 0.25, unknown=None) -> dict:
    """A scenario in the foundation's format: the detected obstacles, then the unknown-space polygons (each
    with ``kind: unknown``; ``unknown``: precomputed :meth:`PerceptionResult.unknown_regions`, or None to compute them here).
    Each sigma gets the localisation drift over its distance from ``start`` (``SigmaRule.drift_per_m``).
    The workspace defaults to the cloud's xy extent from (0, 0)."""
    if workspace is None:
        hi = result.extent[1]
        workspace = [round(float(max(hi[0], start[0] + robot_radius, goal[0] + robot_radius)), 3),
                     round(float(max(hi[1], start[1] + robot_radius, goal[1] + robot_radius)), 3)]
    if unknown is None:
        unknown = result.unknown_regions(workspace, start, goal, robot_radius)
    exact = [o.to_dict(exact=True) for o in result.obstacles] + [
        {"polygon": [[float(a), float(b)] for a, b in u.vertices], "sigma": result.unknown_options.sigma_m,
         "kind": "unknown"} for u in unknown]
    for o in exact:  # the localisation drift over the gap (m) from the start to the footprint (0 inside)
        o["sigma"] = result.sigma_rule.with_drift_from(o["sigma"], o, start)
    obstacles = [{**_rounded(o), **({"kind": o["kind"]} if "kind" in o else {})} for o in exact]
    described = f"perceived from a point cloud: {len(result.obstacles)} obstacles, {result.n_used} points" \
        + (f" (voxel {result.voxel_m:.3g} m)" if result.voxel_m else "")
    if unknown:
        n = len(result.obstacles)
        described += (f"; obstacles[{n}:] are {len(unknown)} polygons of unknown space "
                      f"({sum(u.unknown_m2 for u in unknown):.2f} m^2 no capture saw)")
    return {
        "name": name,
        "description": described,
        "workspace": list(workspace),
        "robot": {"radius": robot_radius},
        "start": [float(v) for v in start],
        "goal": [float(v) for v in goal],
        "goal_tolerance": {"position": goal_tolerance},
        "obstacles": obstacles,
    }
