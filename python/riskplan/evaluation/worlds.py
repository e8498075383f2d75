"""One world drawn from a scenario's uncertain obstacles: what a sensor would see and the rover would drive in.

A scenario is a belief about the world: nominal boundaries, each with a boundary uncertainty sigma_i (m).
Monte Carlo validation (:func:`riskplan.evaluation.monte_carlo`) integrates over that belief, drawing every
obstacle's boundary displacement delta_i ~ N(0, sigma_i) afresh per run (its clearance becomes d_i - delta_i).
A perception benchmark needs one such world held fixed instead: the sensor must see the world the rover then
drives in, or the map it perceives cannot know where the boundary really is.

:func:`draw_displacements` draws one delta (n,) m, seeded; :func:`realized_world` builds that world's geometry
(each boundary moved outward by delta_i) for the cloud simulator; ``monte_carlo(..., displacement=delta)``
validates a plan in it, with the tracking noise as the only randomness left.

Shrinking stops at ``min_inradius`` (m): an obstacle keeps a core of at least that inradius, so the world
the sensor sees and the clearance d_i - delta_i the Monte Carlo checks describe the same rock.
"""

from __future__ import annotations

import math

import numpy as np

from riskplan.scenario.loader import scenario_from_dict
from riskplan.scenario.model import CircleObstacle, Scenario

MIN_INRADIUS = 0.02  # m: the smallest core an obstacle shrinks to


def _half_plane_clip(poly: np.ndarray, n: np.ndarray, c: float) -> np.ndarray:
    """The part of the convex polygon (k, 2) with n . x <= c (Sutherland-Hodgman against one line)."""
    out = []
    s = poly @ n - c
    for i in range(len(poly)):
        j = (i + 1) % len(poly)
        if s[i] <= 0:
            out.append(poly[i])
        if (s[i] < 0 < s[j]) or (s[j] < 0 < s[i]):
            t = s[i] / (s[i] - s[j])
            out.append(poly[i] + t * (poly[j] - poly[i]))
    return np.array(out).reshape(-1, 2)


def _outward_normals(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals (n, 2) of the edges v[i] -> v[i+1] of a counter-clockwise polygon, and the lines'
    offsets c (n,), so that the polygon is {x : normals @ x <= c}."""
    e = np.roll(v, -1, axis=0) - v
    normals = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
    return normals, np.einsum("ij,ij->i", normals, v)


def _inset(v: np.ndarray, t: float) -> np.ndarray:
    """The convex polygon v (n, 2), counter-clockwise, with every edge moved inward by t >= 0 (m): exactly the
    points at least t inside it. Empty (0, 2) when t exceeds the inradius."""
    normals, c = _outward_normals(v)
    poly = v.copy()
    for n, ci in zip(normals, c):
        poly = _half_plane_clip(poly, n, ci - t)
        if len(poly) < 3:
            return np.zeros((0, 2))
    return poly


def _simple(p: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """The convex polygon p (k, 2) without repeated or collinear vertices (within tol m), as clipping leaves
    them where a line passes through a vertex."""
    keep = list(p)
    changed = True
    while changed and len(keep) > 3:
        changed = False
        for i in range(len(keep)):
            a, b, c = keep[i - 1], keep[i], keep[(i + 1) % len(keep)]
            if abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) <= tol * max(
                    np.linalg.norm(c - a), tol) or np.linalg.norm(b - a) <= tol:
                del keep[i]
                changed = True
                break
    return np.array(keep)


def _polygon_area(p: np.ndarray) -> float:
    return 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])) if len(p) >= 3 else 0.0


def inradius(obstacle) -> float:
    """Radius (m) of the largest disc inside an obstacle (bisection on the inset polygon for polygons)."""
    if isinstance(obstacle, CircleObstacle):
        return float(obstacle.radius)
    v = np.asarray(obstacle.vertices, dtype=float)
    lo, hi = 0.0, 0.5 * float(np.max(np.ptp(v, axis=0)))
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _polygon_area(_inset(v, mid)) > 0.0 else (lo, mid)
    return lo


def _offset_out(v: np.ndarray, t: float, max_step: float = math.pi / 8) -> np.ndarray:
    """A convex polygon holding every point within t > 0 (m) of the convex polygon v (n, 2), counter-clockwise:
    each corner's arc is circumscribed by segments turning at most ``max_step`` rad, so the polygon lies at most
    t (1 / cos(max_step / 2) - 1) (m) outside the exact rounded offset."""
    normals, _ = _outward_normals(v)
    ang = np.arctan2(normals[:, 1], normals[:, 0])
    out = []
    for i in range(len(v)):
        a0, a1 = ang[i - 1], ang[i]            # the normals of the edges into and out of vertex i
        turn = (a1 - a0) % (2 * math.pi)
        m = max(1, math.ceil(turn / max_step))
        s = turn / m
        for j in range(m):
            a = a0 + (j + 0.5) * s
            out.append(v[i] + t / math.cos(s / 2) * np.array([math.cos(a), math.sin(a)]))
    return np.array(out)


def draw_displacements(scenario: Scenario, seed: int, min_inradius: float = MIN_INRADIUS) -> np.ndarray:
    """One world's boundary displacements delta (n,) m, delta_i ~ N(0, sigma_i) as the Monte Carlo draws them
    (outward positive), clipped below so that every obstacle keeps ``min_inradius`` (m) of its core."""
    if not min_inradius >= 0:
        raise ValueError(f"draw_displacements: min_inradius must be >= 0 m, got {min_inradius}")
    rng = np.random.default_rng(seed)
    delta = rng.normal(0.0, 1.0, len(scenario.obstacles)) * scenario.sigmas
    floor = np.array([min(0.0, min_inradius - inradius(o)) for o in scenario.obstacles])
    return np.maximum(delta, floor) if len(delta) else delta


def realized_world(scenario: Scenario, displacement) -> Scenario:
    """The scenario with every obstacle's boundary moved outward by displacement[i] (m; negative moves it in):
    circles change their radius, polygons are inset exactly or offset with rounded (circumscribed) corners.
    Sigmas are kept, so the result is still a valid scenario (validated as a file would be); the cloud simulator
    reads only its geometry."""
    delta = np.asarray(displacement, dtype=float)
    if delta.shape != (len(scenario.obstacles),) or not np.all(np.isfinite(delta)):
        raise ValueError(f"realized_world: displacement must be finite, shape ({len(scenario.obstacles)},), "
                         f"got shape {delta.shape}")
    doc = scenario.to_dict()
    doc["name"] = f"{scenario.name}-world"
    doc["description"] = f"one world drawn from {scenario.name}: every boundary displaced by its delta_i"
    for o, d, out in zip(scenario.obstacles, delta, doc["obstacles"]):
        if d < 0 and not -d < inradius(o):
            raise ValueError(f"realized_world: displacement {d:g} m removes an obstacle of inradius {inradius(o):g} m")
        if isinstance(o, CircleObstacle):
            out["circle"]["radius"] = float(o.radius + d)
        elif d != 0:
            v = np.asarray(o.vertices, dtype=float)
            out["polygon"] = _simple(_offset_out(v, d) if d > 0 else _inset(v, -d)).tolist()
    return scenario_from_dict(doc, source=f"{scenario.source} (one world)")
