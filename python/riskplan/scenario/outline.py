"""Obstacle outlines: the nominal boundary, and the boundary grown or shrunk by
an offset (the +-sigma bands of figures and of ROS markers); convex polygons
grown or shrunk as polygons (one world's rocks, riskplan.evaluation.worlds),
and an obstacle's inradius."""

from __future__ import annotations

import math

import numpy as np

from riskplan.scenario.model import CircleObstacle


def obstacle_outline(obstacle, offset: float, n: int = 200) -> np.ndarray:
    """Closed outline of the obstacle grown (offset > 0) or shrunk by `offset` (m), (n, 2)."""
    if isinstance(obstacle, CircleObstacle):
        r = max(obstacle.radius + offset, 0.0)
        t = np.linspace(0, 2 * np.pi, n)
        return obstacle.center + r * np.stack([np.cos(t), np.sin(t)], axis=1)
    v = np.asarray(obstacle.vertices)
    if offset >= 0:  # Minkowski sum with a disc: edges pushed out, arcs at vertices
        pts = []
        m = len(v)
        for i in range(m):
            a, b, c = v[i - 1], v[i], v[(i + 1) % m]
            n0 = np.array([b[1] - a[1], a[0] - b[0]]); n0 /= np.linalg.norm(n0)
            n1 = np.array([c[1] - b[1], b[0] - c[0]]); n1 /= np.linalg.norm(n1)
            t0, t1 = np.arctan2(n0[1], n0[0]), np.arctan2(n1[1], n1[0])
            if t1 < t0:
                t1 += 2 * np.pi
            t = np.linspace(t0, t1, 12)
            pts.append(b + offset * np.stack([np.cos(t), np.sin(t)], axis=1))
        out = np.concatenate(pts)
    else:  # inward: every edge moved in and clipped; past the inradius, the point left at its centre
        out = _inset(v.astype(float), -offset)
        if len(out) < 3:
            out = np.mean(v, axis=0)[None, :]
    return np.vstack([out, out[:1]])


def polygon_area(vertices) -> float:
    """Area (m^2) of a simple polygon (n, 2), either orientation (the shoelace formula)."""
    v = np.asarray(vertices, dtype=float)
    return 0.5 * abs(float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])))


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


def _ccw(v: np.ndarray) -> np.ndarray:
    """The polygon's vertices (n, 2) in counter-clockwise order."""
    area2 = float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
    return v if area2 >= 0 else v[::-1]


def _outward_normals(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit outward normals (n, 2) of the edges v[i] -> v[i+1] of a counter-clockwise polygon, and the lines'
    offsets c (n,), so that the polygon is {x : normals @ x <= c}."""
    e = np.roll(v, -1, axis=0) - v
    normals = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
    return normals, np.einsum("ij,ij->i", normals, v)


def _inset(v: np.ndarray, t: float) -> np.ndarray:
    """The convex polygon v (n, 2), either orientation, with every edge moved inward by t >= 0 (m): exactly the
    points at least t inside it. Empty (0, 2) when t exceeds the inradius."""
    v = _ccw(v)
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


def inradius(obstacle) -> float:
    """Radius (m) of the largest disc inside an obstacle (bisection on the inset polygon for polygons)."""
    if isinstance(obstacle, CircleObstacle):
        return float(obstacle.radius)
    v = np.asarray(obstacle.vertices, dtype=float)
    lo, hi = 0.0, 0.5 * float(np.max(np.ptp(v, axis=0)))
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if len(inset := _inset(v, mid)) >= 3 and polygon_area(inset) > 0.0 else (lo, mid)
    return lo


def grown_polygon(vertices, t: float, max_step: float = math.pi / 8) -> np.ndarray:
    """A convex polygon (counter-clockwise) holding every point within t > 0 (m) of the convex polygon (n, 2):
    each corner's arc is circumscribed by segments turning at most ``max_step`` rad, so the polygon lies at most
    t (1 / cos(max_step / 2) - 1) (m) outside the exact rounded offset (the Minkowski sum with a disc)."""
    if not t > 0:
        raise ValueError(f"grown_polygon: the offset must be > 0 m, got {t}")
    v = _ccw(np.asarray(vertices, dtype=float))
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
    return _simple(np.array(out))


def inset_polygon(vertices, t: float) -> np.ndarray:
    """The convex polygon (n, 2) shrunk by t >= 0 (m), counter-clockwise: exactly the points at least t inside
    it, every edge moved in and clipped (an edge may vanish). Raises ValueError when t reaches the inradius."""
    if not t >= 0:
        raise ValueError(f"inset_polygon: the offset must be >= 0 m, got {t}")
    out = _inset(np.asarray(vertices, dtype=float), t)
    if len(out) < 3 or polygon_area(out) <= 0.0:
        raise ValueError(f"inset_polygon: {t:g} m reaches the polygon's inradius; nothing is left")
    return _simple(out)

def rounded_convex_polygon(vertices, decimals: int = 4) -> list:
    """The polygon's vertices rounded to ``decimals`` (m; 4: 0.1 mm, the file format's precision), as a polygon
    the scenario loader accepts: rounding can leave a nearly collinear vertex just concave, or two vertices equal,
    and then the vertices are the convex hull of the rounded points with the degenerate ones dropped (the shape
    moves by at most the rounding). Unchanged, and in its order, whenever the rounded polygon is already one the
    loader accepts (the C++ check, geometry/shapes.cpp)."""
    from scipy.spatial import ConvexHull, QhullError

    from riskplan import _core

    p = np.round(np.asarray(vertices, dtype=float), decimals)
    if not _core.convex_polygon_problem([list(v) for v in p]):
        return p.tolist()
    p = np.unique(p, axis=0)
    try:
        p = p[ConvexHull(p).vertices]           # counter-clockwise, strictly convex up to Qhull's precision
    except (QhullError, ValueError):
        return p.tolist()                        # fewer than 3 distinct points: the loader names the problem
    scale = float(np.ptp(p, axis=0).max()) or 1.0
    while len(p) > 3:                            # drop what the loader calls collinear (its tolerance, 1e-12 s^2)
        a, b, c = np.roll(p, 1, axis=0), p, np.roll(p, -1, axis=0)
        turn = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        flat = np.flatnonzero(np.abs(turn) <= 1e-9 * scale * scale)
        if not len(flat):
            break
        p = np.delete(p, flat[0], axis=0)
    return p.tolist()
