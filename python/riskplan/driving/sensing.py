"""What the drive's rover sees: captures of the true world from its true pose, placed in the map by the pose it
believes, and the perceived map of every capture so far.

- A capture is the simulated stereo camera (riskplan.perception.simulate) at the rover's true pose, its
  azimuth window ``fov_deg`` centred on the heading (a mast camera) or all round (360), each with its own range
  noise (depth sigma 0.004 r^2).
- The rover registers each cloud with its believed pose: the points, rotated and shifted from the true pose's
  frame to the believed one, so a localisation error moves everything it sees by that error.
- The map of the moment: every capture perceived together (riskplan.perception.perceive, each point weighed by
  its capture's noise), with the space no capture saw as obstacles of kind unknown, kept clear of the rover, the
  plan's start and the goal. With a prior (an orbital map), the prior's obstacles join the perceived ones and no
  space counts as unknown.

Units: metres, radians (degrees in the options).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from riskplan.angles import wrap_angle
from riskplan.perception import PerceptionOptions, perceive
from riskplan.perception.pipeline import PerceptionResult, to_scenario_dict
from riskplan.perception.simulate import StereoSensor, simulate_cloud
from riskplan.perception.visibility import UnknownSpaceOptions, unknown_regions
from riskplan.scenario.loader import scenario_from_dict


@dataclass(frozen=True)
class Capture:
    points: np.ndarray   # (N, 3) m, in the map frame of the believed pose
    origin: np.ndarray   # (3,) m, the believed camera position
    true_origin: np.ndarray  # (3,) m, where the camera really was
    t: float = 0.0           # s, mission time of the capture


def capture(world, true_pose, believed_pose, camera, seed: int, t: float = 0.0) -> Capture:
    """One capture of ``world`` (the true scenario) from ``true_pose`` (5,), registered at ``believed_pose``, at
    mission time ``t`` (s)."""
    heading = float(np.degrees(wrap_angle(float(true_pose[2]))))
    half = 0.5 * camera.fov_deg
    azimuth = (-180.0, 180.0) if camera.fov_deg >= 360.0 else (heading - half, heading + half)
    sensor = StereoSensor(origin=(float(true_pose[0]), float(true_pose[1]), camera.height_m), azimuth_deg=azimuth,
                          azimuth_step_deg=camera.step_deg, elevation_step_deg=camera.step_deg,
                          max_range=camera.range_m)
    pts = simulate_cloud(world, sensor, seed=seed)
    # true frame -> believed frame: rotate by the heading error (zero here: heading is measured) and shift
    shift = np.asarray(believed_pose[:2], dtype=float) - np.asarray(true_pose[:2], dtype=float)
    placed = pts.copy()
    placed[:, :2] += shift
    origin = np.array([believed_pose[0], believed_pose[1], camera.height_m], dtype=float)
    return Capture(placed, origin, np.array([true_pose[0], true_pose[1], camera.height_m], dtype=float), float(t))


def perceived_map(captures, base, start, keep_clear, options: PerceptionOptions, prior=None,
                  prior_sigma_m: float = 0.0):
    """(PerceptionResult, scenario document) of every capture so far: ``base`` gives the workspace, rover and
    goal; ``start`` (5,) the plan's start; ``keep_clear`` more positions (2,) the unknown space must leave clear
    (the rover's own); ``prior``: a scenario whose obstacles are known beforehand (then no unknown space)."""
    pts = np.concatenate([c.points for c in captures])
    origins = np.array([c.origin for c in captures])
    ids = np.concatenate([np.full(len(c.points), i) for i, c in enumerate(captures)])
    if prior is not None:
        options = replace(options, unknown=UnknownSpaceOptions(enabled=False))
    result = perceive(pts, origins, options, capture=ids)
    r = base.robot_radius
    unknown = ()
    if result.visibility is not None:
        clear = r + options.unknown.keep_clear_m
        keep_out = [(np.asarray(p, dtype=float)[:2], clear) for p in [start, base.goal, *keep_clear]]
        unknown = unknown_regions(result.visibility, base.workspace, keep_out, options.unknown)
    doc = to_scenario_dict(result, f"{base.name}-perceived", [float(v) for v in start], list(base.goal),
                           robot_radius=r, workspace=list(base.workspace),
                           goal_tolerance=base.goal_tolerance_position, unknown=unknown)
    if prior is not None:
        for o in prior.to_dict()["obstacles"]:
            o = dict(o)
            o["sigma"] = float(np.hypot(o["sigma"], prior_sigma_m))
            doc["obstacles"].append(o)
    return result, doc


def _vertices(o: dict) -> np.ndarray:
    return np.asarray(o["polygon"], dtype=float)


def _same_within(new: dict, old: dict, tolerance_m: float, sigma_tolerance: float) -> bool:
    """Whether two obstacle documents differ by less than the tolerances: the boundary by ``tolerance_m`` (m;
    circles: centre and radius, polygons: every vertex of each within it of the other's), sigma by the fraction
    ``sigma_tolerance``, and the kind not at all."""
    if new.get("kind", "rock") != old.get("kind", "rock"):
        return False
    if abs(new["sigma"] - old["sigma"]) > sigma_tolerance * old["sigma"]:
        return False
    if "circle" in new and "circle" in old:
        a, b = new["circle"], old["circle"]
        return (np.hypot(*(np.subtract(a["center"], b["center"]))) + abs(a["radius"] - b["radius"])) <= tolerance_m
    if "polygon" in new and "polygon" in old:
        a, b = _vertices(new), _vertices(old)
        d = np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1))
        return bool(d.min(axis=1).max() <= tolerance_m and d.min(axis=0).max() <= tolerance_m)
    return False


def stabilised(doc: dict, previous: dict | None, tolerance_m: float, sigma_tolerance: float) -> dict:
    """The map ``doc`` with each obstacle that differs from one of ``previous``'s by less than the tolerances
    replaced by that one (see :func:`_same_within`). Perceiving every capture again moves each boundary by a
    few millimetres from cycle to cycle; a replanner that keeps its tree re-tracks every edge near an obstacle
    that changed, so such jitter, far below the boundaries' sigma, would cost a full re-costing per cycle."""
    if not previous:
        return doc
    old = list(previous.get("obstacles", []))
    out = []
    for o in doc["obstacles"]:
        match = next((p for p in old if _same_within(o, p, tolerance_m, sigma_tolerance)), None)
        if match is not None:
            old.remove(match)
        out.append(match if match is not None else o)
    return dict(doc, obstacles=out)


def clear_of(doc: dict, start, goal):
    """The scenario of ``doc`` with start and goal set, or None when either lies inside a perceived obstacle
    (the rover cannot plan from there on this map)."""
    from riskplan.errors import ScenarioError

    d = dict(doc, start=[float(v) for v in start], goal=[float(v) for v in goal])
    try:
        return scenario_from_dict(d, source="perceived map")
    except ScenarioError:
        return None


__all__ = ["Capture", "PerceptionResult", "capture", "clear_of", "perceived_map", "stabilised"]
