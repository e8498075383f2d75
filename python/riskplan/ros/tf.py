"""A small transform buffer of ``/tf`` and ``/tf_static`` (tf2_msgs/TFMessage).

It answers one question: where does a frame sit in its tree's root frame at a
time? Each link is taken from the transform nearest in time to the request
(static links hold at every time); there is no interpolation, which for a
parked or slow rover capturing a cloud is well inside the perception's sigma.
"""

from __future__ import annotations

import bisect

import numpy as np

from riskplan.errors import RiskplanError


def quaternion_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion (x, y, z, w); normalised first."""
    q = np.array([x, y, z, w], dtype=float)
    n = np.linalg.norm(q)
    if not n > 0:
        raise RiskplanError("tf: a zero quaternion is not a rotation")
    x, y, z, w = q / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _matrix(transform) -> np.ndarray:
    t, r = transform.translation, transform.rotation
    T = np.eye(4)
    T[:3, :3] = quaternion_matrix(r.x, r.y, r.z, r.w)
    T[:3, 3] = [t.x, t.y, t.z]
    return T


def _frame(name: str) -> str:
    return name[1:] if name.startswith("/") else name  # ROS 1 frames may carry a leading slash


class TfBuffer:
    """Parent links by child frame: static ones, and time series of dynamic ones (ns)."""

    def __init__(self):
        self._static: dict[str, tuple[str, np.ndarray]] = {}
        self._dynamic: dict[str, list[tuple[int, str, np.ndarray]]] = {}

    def __bool__(self) -> bool:
        return bool(self._static or self._dynamic)

    def add(self, msg, static: bool) -> None:
        """Add every transform of a tf2_msgs/TFMessage."""
        for tr in msg.transforms:
            child, parent = _frame(tr.child_frame_id), _frame(tr.header.frame_id)
            T = _matrix(tr.transform)
            if static:
                self._static[child] = (parent, T)
            else:
                t = int(tr.header.stamp.sec) * 1_000_000_000 + int(tr.header.stamp.nanosec)
                bisect.insort(self._dynamic.setdefault(child, []), (t, parent, T), key=lambda e: e[0])

    def _parent(self, frame: str, t_ns: int):
        if frame in self._static:
            return self._static[frame]
        series = self._dynamic.get(frame)
        if not series:
            return None
        i = bisect.bisect_left(series, t_ns, key=lambda e: e[0])
        near = [j for j in (i - 1, i) if 0 <= j < len(series)]
        j = min(near, key=lambda j: abs(series[j][0] - t_ns))
        return series[j][1], series[j][2]

    def to_root(self, frame: str, t_ns: int) -> tuple[str, np.ndarray]:
        """(root frame, (4, 4) pose of ``frame`` in it) at ``t_ns``; (frame, I) when nothing links it."""
        frame = _frame(frame)
        T, seen = np.eye(4), [frame]
        while (link := self._parent(frame, t_ns)) is not None:
            parent, P = link
            if parent in seen:
                raise RiskplanError(f"tf: the frames {' -> '.join(seen + [parent])} form a loop")
            T = P @ T
            frame = parent
            seen.append(frame)
        return frame, T
