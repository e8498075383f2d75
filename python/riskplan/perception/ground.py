"""Ground removal by a seeded RANSAC plane fit (handles gentle slopes).

Planes tilted more than ``max_tilt_deg`` from horizontal are not ground.
The best plane (most inliers within ``inlier_m``) is refined by least squares
on its inliers; points higher than ``min_height_m`` above it (and below
``max_height_m``, to drop overhangs) are obstacle points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GroundPlane:
    normal: np.ndarray  # (3,) unit, z > 0
    offset: float       # n . p + offset = 0 on the plane
    inliers: int

    def height(self, pts):
        """Signed height of points above the plane (m)."""
        return pts @ self.normal + self.offset


def fit_ground(pts: np.ndarray, inlier_m: float, max_tilt_deg: float, iterations: int, seed: int) -> GroundPlane | None:
    rng = np.random.default_rng(seed)
    n_pts = len(pts)
    if n_pts < 3:
        return None
    sample = pts if n_pts <= 50_000 else pts[rng.choice(n_pts, 50_000, replace=False)]
    cos_tilt = np.cos(np.deg2rad(max_tilt_deg))
    best = None
    for _ in range(iterations):
        a, b, c = sample[rng.choice(len(sample), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-9:
            continue
        n = n / norm
        if n[2] < 0:
            n = -n
        if n[2] < cos_tilt:
            continue
        d = -n @ a
        count = int(np.sum(np.abs(sample @ n + d) < inlier_m))
        if best is None or count > best[2]:
            best = (n, d, count)
    if best is None:
        return None
    n, d, _ = best
    inl = np.abs(sample @ n + d) < inlier_m
    q = sample[inl]
    # least squares z = a x + b y + c on the inliers
    M = np.column_stack([q[:, 0], q[:, 1], np.ones(len(q))])
    coef, *_ = np.linalg.lstsq(M, q[:, 2], rcond=None)
    n = np.array([-coef[0], -coef[1], 1.0])
    scale = np.linalg.norm(n)
    n, off = n / scale, -coef[2] / scale
    if n[2] < cos_tilt:
        return None
    return GroundPlane(n, float(off), int(np.sum(np.abs(pts @ n + off) < inlier_m)))
