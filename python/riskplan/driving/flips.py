"""Path flips: a new route that passes an obstacle on the other side than the route it replaces (the
flip-flopping a replanning rover must not do; DrivePlanning.flip_margin guards it). Units: metres."""

from __future__ import annotations

import numpy as np

from riskplan.scenario.model import CircleObstacle


def side(path_xy: np.ndarray, point: np.ndarray) -> float:
    """+1 / -1: the side of the path (left / right) the point lies on at the path's closest approach."""
    d = np.hypot(*(path_xy - point).T)
    i = int(np.argmin(d))
    j = min(i + 1, len(path_xy) - 1)
    i = j - 1 if j == i else i
    tangent = path_xy[j] - path_xy[i]
    rel = point - path_xy[i]
    return float(np.sign(tangent[0] * rel[1] - tangent[1] * rel[0]))


def path_flip(old_xy: np.ndarray, new_xy: np.ndarray, obstacles, within_m: float = 1.0) -> bool:
    """Whether the new route passes some obstacle (its centre) on the other side than the old one did, among
    the obstacles both pass within ``within_m`` (m)."""
    if len(old_xy) < 2 or len(new_xy) < 2:
        return False
    for o in obstacles:
        c = np.asarray(o.center if isinstance(o, CircleObstacle) else np.mean(o.vertices, axis=0), dtype=float)
        if min(np.hypot(*(old_xy - c).T).min(), np.hypot(*(new_xy - c).T).min()) > within_m:
            continue
        if side(old_xy, c) * side(new_xy, c) < 0:
            return True
    return False


__all__ = ["path_flip", "side"]
