"""Residual targets from logs, in one place.

Accelerations come from smoothed finite differences of the measured
velocities (Savitzky-Golay derivative, window ``window_s`` seconds, quadratic),
and the residual target is what the nominal model does not explain:

    d_target = a_measured - (u - v_smoothed) / tau

Inputs of the regression are the smoothed velocity state v (N, 2) and the
command u (N, 2); targets d (N, 2). Rows within half a window of either end
are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter

from riskplan.dynamics.logs import LogError


@dataclass(frozen=True)
class ResidualData:
    """v (N, 2) m/s, rad/s; u (N, 2); d (N, 2) m/s^2, rad/s^2; t (N,) s."""

    t: np.ndarray
    v: np.ndarray
    u: np.ndarray
    d: np.ndarray

    def __len__(self):
        return len(self.t)

    def take(self, idx) -> "ResidualData":
        return ResidualData(self.t[idx], self.v[idx], self.u[idx], self.d[idx])


def residual_targets(log: dict, rover, window_s: float = 0.15) -> ResidualData:
    t = log["t"]
    dt = float(np.median(np.diff(t)))
    if np.max(np.abs(np.diff(t) - dt)) > 0.1 * dt:
        raise LogError("log: the sample period varies by more than 10%; resample to a fixed rate first")
    win = max(5, int(round(window_s / dt)) | 1)
    if len(t) < 2 * win:
        raise LogError(f"log: {len(t)} rows is too short for a {win}-sample smoothing window")
    vel = np.stack([log["v_x"], log["omega"]], axis=1)
    v_s = savgol_filter(vel, win, 2, axis=0)
    a = savgol_filter(vel, win, 2, deriv=1, delta=dt, axis=0)
    u = np.stack([log["v_cmd"], log["omega_cmd"]], axis=1)
    tau = np.array([rover.tau_v, rover.tau_omega])
    d = a - (u - v_s) / tau
    keep = slice(win // 2, len(t) - win // 2)
    return ResidualData(t[keep], v_s[keep], u[keep], d[keep])


def time_blocks(t: np.ndarray, block_s: float) -> np.ndarray:
    """Index of the contiguous time block of each sample (splits respect time correlation)."""
    return np.floor((t - t[0]) / block_s).astype(int)


def split_blocks(t: np.ndarray, block_s: float, fractions, seed: int):
    """Assign whole time blocks to len(fractions) groups at random (seeded); list of index arrays."""
    blocks = time_blocks(t, block_s)
    ids = np.unique(blocks)
    rng = np.random.default_rng(seed)
    perm = rng.permutation(ids)
    cuts = np.round(np.cumsum(fractions) / np.sum(fractions) * len(ids)).astype(int)
    groups, start = [], 0
    for c in cuts:
        chosen = np.isin(blocks, perm[start:c])
        groups.append(np.flatnonzero(chosen))
        start = c
    return groups
