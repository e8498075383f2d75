"""Obstacle points -> clusters (DBSCAN) -> footprints.

DBSCAN (scikit-learn) on the horizontal coordinates: it needs no number of
clusters, leaves isolated noise points unassigned (no phantom obstacles from
stray returns), and its eps has a physical meaning (the largest gap inside
one obstacle, m). Each cluster's footprint is the convex hull of its points
(simplified to at most ``max_vertices``), or a circle when a least-squares
circle through all the cluster's points explains them at least as well
(RMS boundary distance at most ``circle_tol`` times the polygon's; measured:
near boulders 0.4-0.6, boxes seen from a corner 0.95-1.1).
The circle fit uses every point, so a half-seen boulder (a stereo camera
sees one side) still gets the right centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError


@dataclass(frozen=True)
class Footprint:
    kind: str                # "circle" or "polygon"
    center: np.ndarray       # (2,) m
    radius: float            # circle radius, or the polygon's circumradius about center (m)
    vertices: np.ndarray     # (n, 2) counter-clockwise (polygon) or empty
    points: np.ndarray       # (N, 3) the cluster's points
    fit_residual: float      # RMS distance of the cluster's xy points to the footprint boundary, m


def cluster_points(xy: np.ndarray, eps: float, min_samples: int) -> np.ndarray:
    from sklearn.cluster import DBSCAN

    if len(xy) == 0:
        return np.zeros(0, dtype=int)
    return DBSCAN(eps=eps, min_samples=min_samples).fit_predict(xy)


def _circle_fit(p):
    """Algebraic (Kasa) least-squares circle: (center, radius)."""
    A = np.column_stack([2 * p[:, 0], 2 * p[:, 1], np.ones(len(p))])
    b = np.sum(p ** 2, axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    c = sol[:2]
    r = float(np.sqrt(max(sol[2] + c @ c, 1e-12)))
    return c, r


def _simplify(v: np.ndarray, max_vertices: int, min_edge: float) -> np.ndarray:
    """Drop hull vertices that add least area until <= max_vertices and no edge is shorter than min_edge."""
    v = v.copy()
    while len(v) > 3:
        prev, nxt = np.roll(v, 1, axis=0), np.roll(v, -1, axis=0)
        area = 0.5 * np.abs((v[:, 0] - prev[:, 0]) * (nxt[:, 1] - prev[:, 1]) - (nxt[:, 0] - prev[:, 0]) * (v[:, 1] - prev[:, 1]))
        edge = np.linalg.norm(nxt - v, axis=1)
        if len(v) <= max_vertices and edge.min() >= min_edge and area.min() > 1e-6:
            break
        v = np.delete(v, int(np.argmin(area)), axis=0)
    return v


def _polygon_boundary_distance(xy, v):
    d = np.full(len(xy), np.inf)
    for i in range(len(v)):
        a, b = v[i], v[(i + 1) % len(v)]
        e = b - a
        t = np.clip(((xy - a) @ e) / (e @ e), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(xy - (a + t[:, None] * e), axis=1))
    return d


def fit_footprint(points: np.ndarray, circle_tol: float, max_vertices: int, min_edge: float) -> Footprint | None:
    xy = points[:, :2]
    try:
        hull = ConvexHull(xy)
    except (QhullError, ValueError):
        return None
    v = xy[hull.vertices]  # counter-clockwise for 2-D hulls
    poly = _simplify(v, max_vertices, min_edge)
    if len(poly) < 3:
        return None
    poly_res = float(np.sqrt(np.mean(_polygon_boundary_distance(xy, poly) ** 2)))
    c, r = _circle_fit(xy)
    circ_res = float(np.sqrt(np.mean((np.linalg.norm(xy - c, axis=1) - r) ** 2)))
    if circ_res <= circle_tol * poly_res and r < 4.0 * float(np.max(np.linalg.norm(v - v.mean(axis=0), axis=1))):
        return Footprint("circle", c, r, np.zeros((0, 2)), points, circ_res)
    center = poly.mean(axis=0)
    return Footprint("polygon", center, float(np.max(np.linalg.norm(poly - center, axis=1))), poly, points, poly_res)
