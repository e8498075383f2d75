"""Lane packing of a trajectory's edges for the batched JAX rollouts.

Edges have different substep counts n_k (AO-RRT samples each edge's
duration). Running every edge for the longest edge's n_max substeps and
masking the rest wastes the masked work (about a third of it on the bundled
scenarios). Instead the edges are packed, first-fit decreasing, into
``lanes`` of ``length`` substeps each: a lane runs its edges one after the
other, and at each edge's first substep the rollout restarts from that edge's
start knot, so no value or derivative flows from one edge into the next.

Shapes are bucketed (``length`` to a multiple of ``LENGTH_BUCKET``, the lane
count to a multiple of ``LANE_BUCKET``, the edge count to a multiple of
``EDGE_BUCKET``) so that the trajectories of one scenario, which differ by a
few edges or substeps, share one XLA compilation.

Arrays (all int64 or bool, shape (lanes, length) unless noted):
    edge    edge index of each slot; empty slots hold ``edges`` (one past the
            padded edge range: a dummy edge whose outputs are dropped)
    first   the slot is its edge's first substep (the rollout restarts there)
    last    (edges,) flat slot index lane * length + t of each edge's last
            substep (a dummy edge points at slot 0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LENGTH_BUCKET = 4
LANE_BUCKET = 4
EDGE_BUCKET = 8


def _round_up(value: int, bucket: int) -> int:
    return -(-int(value) // bucket) * bucket


@dataclass(frozen=True)
class Packing:
    """Where each edge's substeps run; see the module docstring."""

    K: int                 # real edges
    edges: int             # padded edge count (>= K, multiple of EDGE_BUCKET)
    lanes: int
    length: int            # substeps per lane
    edge: np.ndarray       # (lanes, length) int64
    first: np.ndarray      # (lanes, length) bool
    last: np.ndarray       # (edges,) int64

    @property
    def occupancy(self) -> float:
        """Fraction of slots that run a real substep."""
        return float(np.mean(self.edge < self.K))


def pack(substeps) -> Packing:
    """Pack edges with substep counts ``substeps`` (K,), each >= 1."""
    n = np.asarray(substeps, dtype=np.int64)
    if n.ndim != 1 or len(n) == 0:
        raise ValueError(f"pack: substeps must be a non-empty 1-D array, got shape {n.shape}")
    if np.any(n < 1):
        raise ValueError(f"pack: every edge needs at least one substep, got min {int(n.min())}")
    K = len(n)
    length = _round_up(int(n.max()), LENGTH_BUCKET)
    free: list[int] = []            # free substeps left in each lane
    content: list[list[int]] = []   # edges of each lane, in run order
    for k in sorted(range(K), key=lambda k: (-n[k], k)):  # first-fit decreasing, ties by index (deterministic)
        for lane, room in enumerate(free):
            if room >= n[k]:
                free[lane] -= int(n[k])
                content[lane].append(k)
                break
        else:
            free.append(length - int(n[k]))
            content.append([k])
    lanes = _round_up(len(content), LANE_BUCKET)
    edges = _round_up(K, EDGE_BUCKET)
    edge = np.full((lanes, length), edges, dtype=np.int64)
    first = np.zeros((lanes, length), dtype=bool)
    last = np.zeros(edges, dtype=np.int64)
    for lane, ks in enumerate(content):
        t = 0
        for k in ks:
            edge[lane, t:t + n[k]] = k
            first[lane, t] = True
            t += int(n[k])
            last[k] = lane * length + t - 1
    first[:, 0] = True  # empty lanes and slots restart too (from the dummy edge), so nothing carries over
    empty = edge == edges
    first |= empty
    return Packing(K=K, edges=edges, lanes=lanes, length=length, edge=edge, first=first, last=last)
