"""Obstacle outlines: the nominal boundary, and the boundary grown or shrunk by
an offset (the +-sigma bands of figures and of ROS markers)."""

from __future__ import annotations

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
    else:  # inward: move each edge line in and intersect consecutive lines
        m = len(v)
        normals = []
        for i in range(m):
            e = v[(i + 1) % m] - v[i]
            nn = np.array([e[1], -e[0]]) / np.linalg.norm(e)
            normals.append(nn)
        out = []
        for i in range(m):
            n0, n1 = normals[i - 1], normals[i]
            p0, p1 = v[i - 1] + offset * n0, v[i] + offset * n1
            A = np.array([n0, n1]); b = np.array([n0 @ p0, n1 @ p1])
            out.append(np.linalg.solve(A, b))
        out = np.array(out)
    return np.vstack([out, out[:1]])


def polygon_area(vertices) -> float:
    """Area (m^2) of a simple polygon (n, 2), either orientation (the shoelace formula)."""
    v = np.asarray(vertices, dtype=float)
    return 0.5 * abs(float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])))
