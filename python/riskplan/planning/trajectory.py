"""The one trajectory value every planning stage returns (AO-RRT, SCP, Ipopt):
knots, held controls, their durations and substep counts, and the dense
nominal substeps. Results carry it as ``result.trajectory`` and expose its
arrays as their own attributes (:class:`HasTrajectory`).

Shapes and units: states (K+1, 5) [x, y, theta, v_x, omega] (m, m, rad, m/s,
rad/s); controls (K, 2) [v_cmd, omega_cmd] (m/s, rad/s); durations (K,) s;
substeps (K,) int, each edge's RK4 substeps of the model's dt; dense (N, 6)
[t, x, y, theta, v_x, omega], every substep one dt apart. All read-only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.arrays import frozen


@dataclass(frozen=True)
class Trajectory:
    states: np.ndarray
    controls: np.ndarray
    durations: np.ndarray
    substeps: np.ndarray
    dense: np.ndarray

    @classmethod
    def of(cls, states, controls, durations, substeps, dense) -> "Trajectory":
        """Frozen float copies (substeps as int) of the five arrays."""
        return cls(frozen(states), frozen(controls), frozen(durations), frozen(substeps, int), frozen(dense))

    @property
    def edges(self) -> int:
        """K, the number of edges."""
        return len(self.controls)

    @property
    def dt(self) -> float:
        """The model step of the dense rows (s): an edge's duration over its substeps (0 without edges)."""
        return float(self.durations[0] / self.substeps[0]) if len(self.substeps) else 0.0

    def after(self, t: float) -> "Trajectory":
        """The rest of the control path after ``t`` seconds from its start (t rounded to the nearest substep,
        clamped to the path): the edges that end after it, the one it falls in cut to its remaining substeps,
        from the nominal state there. Times of ``dense`` start again at 0. The one cut rule: the drive's route
        (riskplan.driving.route.Route.remaining) and the SCP's warm start use it, and
        tests/python/test_replan.py holds it to the C++ replay of AoRrtPlanner::advance. Without edges left, a
        path of no edge at the last state."""
        n = np.asarray(self.substeps, dtype=int)
        if not len(n):
            return self
        done = int(np.clip(round(float(t) / self.dt), 0, int(n.sum())))
        ends = np.cumsum(n)
        k = int(np.searchsorted(ends, done, side="right"))    # the first edge that ends after the cut
        rest = n[k:].copy()
        if len(rest):
            rest[0] -= done - (int(ends[k - 1]) if k else 0)
        dense = np.array(self.dense[done:], dtype=float)
        dense[:, 0] -= dense[0, 0]
        knots = dense[np.concatenate([[0], np.cumsum(rest)]), 1:]
        return Trajectory.of(knots, np.asarray(self.controls[k:]).reshape(-1, 2), rest * self.dt, rest, dense)

    @classmethod
    def of_controls(cls, dense, controls, substeps, dt: float) -> "Trajectory":
        """A path from its dense nominal rows (N, 6) and its held controls (K, 2) with their substeps (K,): the
        knots are the dense rows where each edge starts, the durations substeps x dt."""
        n = np.asarray(substeps, dtype=int)
        dense = np.asarray(dense, dtype=float)
        knots = dense[np.concatenate([[0], np.cumsum(n)]).astype(int), 1:]
        return cls.of(knots, np.asarray(controls, dtype=float).reshape(-1, 2), n * float(dt), n, dense)

    def to_lists(self) -> dict:
        """The arrays as nested lists, by name (for JSON records)."""
        return {k: np.asarray(getattr(self, k)).tolist() for k in ("states", "controls", "durations", "substeps",
                                                                      "dense")}


class HasTrajectory:
    """A result that holds a :class:`Trajectory` as ``trajectory``: its arrays, read as the result's own."""

    trajectory: Trajectory

    @property
    def states(self) -> np.ndarray:
        return self.trajectory.states

    @property
    def controls(self) -> np.ndarray:
        return self.trajectory.controls

    @property
    def durations(self) -> np.ndarray:
        return self.trajectory.durations

    @property
    def substeps(self) -> np.ndarray:
        return self.trajectory.substeps

    @property
    def dense(self) -> np.ndarray:
        return self.trajectory.dense
