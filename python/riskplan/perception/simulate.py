"""A synthetic stereo-like point cloud of a scenario, for tests and demos.

A sensor at ``origin`` (x, y, z in metres) casts rays on a regular
azimuth x elevation grid (a 360 degree rig by default). Each ray ends on the
nearest surface: the ground (a plane of gentle slope with Gaussian
roughness) or an obstacle, extruded from its footprint to ``obstacle_height``
(m). Obstacles therefore cast occlusion shadows behind them. Stereo depth
noise grows with the square of the range, sigma_z = depth_noise * range^2
(m, with depth_noise in 1/m), applied along the ray. Seeded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.option_table import OptionTable, option
from riskplan.perception.rays import ray_circle, ray_polygon
from riskplan.scenario.model import CircleObstacle


@dataclass(frozen=True)
class StereoSensor(OptionTable):
    origin: tuple = option((0.6, 3.0, 0.6), "(-inf, inf)", "m", "x, y, z; default: near the paper scenario's start, "
                                                                "0.6 m up", length=3)
    azimuth_deg: tuple = option((-180.0, 180.0), "[-360, 360]", "deg", "azimuth span [from, to) of the rays "
                                                                     "(a 360 degree rig by default)", length=2)
    elevation_deg: tuple = option((-45.0, 5.0), "[-90, 90]", "deg", "elevation span [from, to)", length=2)
    azimuth_step_deg: float = option(0.25, "(0, 360]", "deg", "azimuth spacing of the rays")
    elevation_step_deg: float = option(0.25, "(0, 180]", "deg", "elevation spacing of the rays")
    max_range: float = option(12.0, "(0, inf)", "m", "farthest return")
    depth_noise: float = option(0.004, "[0, inf)", "1/m", "sigma along the ray = depth_noise * range^2")
    ground_slope: tuple = option((0.02, -0.01), "(-1, 1)", "-", "dz/dx, dz/dy of the ground plane", length=2)
    ground_roughness: float = option(0.005, "[0, inf)", "m", "std of the ground height")
    obstacle_height: float = option(0.5, "(0, inf)", "m", "height the footprints are extruded to")

    def cross_checks(self):
        problems = []
        for name in ("azimuth_deg", "elevation_deg"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                problems.append(f"{name} must be (from, to) with from < to, got {getattr(self, name)}")
        return problems


def simulate_cloud(scenario, sensor: StereoSensor = StereoSensor(), seed: int = 0, origins=None) -> np.ndarray:
    """Points (N, 3) in metres seen by `sensor` in `scenario`; with `origins` (k, 3), the merged
    captures from each origin (the sensor's other settings unchanged)."""
    if origins is not None:
        from dataclasses import replace
        clouds = [simulate_cloud(scenario, replace(sensor, origin=tuple(map(float, o))), seed + i)
                  for i, o in enumerate(np.atleast_2d(origins))]
        return np.concatenate(clouds)
    rng = np.random.default_rng(seed)
    az = np.deg2rad(np.arange(sensor.azimuth_deg[0], sensor.azimuth_deg[1], sensor.azimuth_step_deg))
    el = np.deg2rad(np.arange(sensor.elevation_deg[0], sensor.elevation_deg[1], sensor.elevation_step_deg))
    A, E = np.meshgrid(az, el)
    A, E = A.ravel(), E.ravel()
    dirs = np.stack([np.cos(E) * np.cos(A), np.cos(E) * np.sin(A), np.sin(E)], axis=1)
    o = np.asarray(sensor.origin, dtype=float)
    gx, gy = sensor.ground_slope
    # ground: z = gx x + gy y; along the ray o + t d: t = (gx ox + gy oy - oz) / (dz - gx dx - gy dy)
    den = dirs[:, 2] - gx * dirs[:, 0] - gy * dirs[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_ground = (gx * o[0] + gy * o[1] - o[2]) / den
    t_ground = np.where((den < 0) & (t_ground > 0), t_ground, np.inf)
    # obstacles: 2-D intersection of the horizontal projection, then the height check
    horiz = np.linalg.norm(dirs[:, :2], axis=1)
    d2 = dirs[:, :2] / np.maximum(horiz, 1e-12)[:, None]
    t_obs = np.full(len(dirs), np.inf)
    for ob in scenario.obstacles:
        if isinstance(ob, CircleObstacle):
            s = ray_circle(o[:2], d2, np.asarray(ob.center), ob.radius)
        else:
            s = ray_polygon(o[:2], d2, np.asarray(ob.vertices))
        t = s / np.maximum(horiz, 1e-12)
        with np.errstate(invalid="ignore"):
            p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * dirs
        ground_there = gx * p[:, 0] + gy * p[:, 1]
        ok = np.isfinite(t) & (p[:, 2] <= ground_there + sensor.obstacle_height) & (p[:, 2] >= ground_there)
        t_obs = np.where(ok & (t < t_obs), t, t_obs)
        # rays over the top edge may hit the lid of the prism: ignored (a stereo camera sees the sides)
    t_hit = np.minimum(t_ground, t_obs)
    keep = np.isfinite(t_hit) & (t_hit <= sensor.max_range)
    t_hit, dirs_k = t_hit[keep], dirs[keep]
    is_ground = (t_ground[keep] <= t_obs[keep])
    noisy_t = t_hit + rng.normal(0.0, 1.0, len(t_hit)) * sensor.depth_noise * t_hit ** 2
    pts = o + noisy_t[:, None] * dirs_k
    pts[is_ground, 2] += rng.normal(0.0, sensor.ground_roughness, int(is_ground.sum()))
    return pts
