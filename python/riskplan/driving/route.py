"""The route a simulated rover drives: plans laid end to end on the mission's clock.

A plan is a chain of edges (a held command for n substeps of the model's dt)
with its dense nominal substeps. A :class:`Route` holds the edges and dense
rows in *mission* time: each plan is spliced in at the time its start state
is reached (the end of the committed prefix), replacing what came after.
Shapes: dense rows (T, 6) [t, x, y, theta, v_x, omega] (s, m, m, rad, m/s,
rad/s), one model step dt apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.planning.trajectory import Trajectory


@dataclass(frozen=True)
class Edge:
    t0: float          # s, mission time of the edge's start
    u: np.ndarray      # (2,) held command (m/s, rad/s)
    n: int             # substeps of dt


@dataclass(frozen=True)
class Route:
    edges: tuple       # Edge, in order
    dense: np.ndarray  # (T, 6) mission-time rows; row 0 is the route's start
    dt: float

    @classmethod
    def of_plan(cls, t0: float, plan, dt: float) -> "Route":
        """A plan (a riskplan.planning.trajectory.Trajectory, or a result that holds one: controls (K, 2),
        substeps (K,), dense (N, 6)) starting at mission time t0."""
        dense = np.array(plan.dense, dtype=float)
        dense[:, 0] = t0 + dt * np.arange(len(dense))
        starts = t0 + dt * np.concatenate([[0], np.cumsum(plan.substeps)[:-1]]) if len(plan.substeps) else []
        edges = tuple(Edge(float(s), np.asarray(u, dtype=float), int(n))
                      for s, u, n in zip(starts, plan.controls, plan.substeps))
        return cls(edges, dense, dt)

    @property
    def t_start(self) -> float:
        return float(self.dense[0, 0])

    @property
    def t_end(self) -> float:
        return float(self.dense[-1, 0])

    def index(self, t: float) -> int:
        """The dense row at mission time t (clamped to the route)."""
        return int(np.clip(round((t - self.t_start) / self.dt), 0, len(self.dense) - 1))

    def state_at(self, t: float) -> np.ndarray:
        """(5,) the nominal state at mission time t (the nearest dense row, clamped)."""
        return self.dense[self.index(t), 1:].copy()

    def rows(self, t_from: float, t_to: float | None = None) -> np.ndarray:
        """The dense rows from t_from to t_to (both included; the end of the route by default)."""
        a = self.index(t_from)
        b = len(self.dense) - 1 if t_to is None else self.index(t_to)
        return self.dense[a:b + 1]

    def splice(self, t: float, other: "Route") -> "Route":
        """This route up to mission time t, then ``other`` (which starts at t, at this route's state there)."""
        k = self.index(t)
        t_cut = float(self.dense[k, 0])
        kept = []
        for e in self.edges:
            if e.t0 + e.n * self.dt <= t_cut + 1e-9:  # wholly before the cut
                kept.append(e)
            elif e.t0 < t_cut - 1e-9:                  # the edge the cut falls in keeps its first substeps
                kept.append(Edge(e.t0, e.u, int(round((t_cut - e.t0) / self.dt))))
        dense = np.concatenate([self.dense[:k], other.dense])
        return Route(tuple(kept) + other.edges, dense, self.dt)

    def truncated(self, t: float) -> "Route":
        """This route up to mission time t (the rest dropped: the rover stops there)."""
        stop = Route((), self.dense[self.index(t):self.index(t) + 1].copy(), self.dt)
        return self.splice(t, stop)

    def trajectory(self) -> Trajectory:
        """The route as a control path (dense times from 0 at its start)."""
        dense = np.array(self.dense, dtype=float)
        dense[:, 0] -= dense[0, 0]
        return Trajectory.of_controls(dense, [e.u for e in self.edges], [e.n for e in self.edges], self.dt)

    def remaining(self, t: float):
        """(controls (K, 2), substeps (K,)) of the rest of the route after mission time t as a control path from
        its state at t (Trajectory.after, the one cut rule)."""
        rest = self.trajectory().after(t - self.t_start)
        return np.asarray(rest.controls, dtype=float).reshape(-1, 2), np.asarray(rest.substeps, dtype=np.int32)

    def retimed(self, t0: float) -> "Route":
        """The same route starting at mission time t0."""
        return Route.of_plan(t0, self.trajectory(), self.dt)

    def length_m(self, t_from: float | None = None) -> float:
        p = self.dense[self.index(t_from) if t_from is not None else 0:, 1:3]
        return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0


__all__ = ["Edge", "Route"]
