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
