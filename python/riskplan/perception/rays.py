"""Horizontal rays against obstacle footprints: the distance (m) along each
unit 2-D direction from a point to the first boundary crossing, ``inf`` where
the ray misses. Shared by the cloud simulator (where rays end) and the
visibility model (where a detected footprint blocks a sensor's view). And the
bearing bins both the visibility model (seen rays per bin) and the sigma rule
(the sectors around a footprint that hold points) count in."""

from __future__ import annotations

import numpy as np


def ray_circle(o: np.ndarray, d: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Distances (N,) along unit directions d (N, 2) from o (2,) to the circle (centre c, radius r);
    inf if missed or if o is inside."""
    oc = o - c
    b = d @ oc
    disc = b * b - (oc @ oc - r * r)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def ray_polygon(o: np.ndarray, d: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Distances (N,) along unit directions d (N, 2) from o (2,) to the nearest edge of the polygon
    with vertices v (n, 2); inf if missed."""
    t_best = np.full(len(d), np.inf)
    for i in range(len(v)):
        a, b = v[i], v[(i + 1) % len(v)]
        e = b - a
        den = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            rhs = a - o
            t = (rhs[0] * (-e[1]) - rhs[1] * (-e[0])) / den
            s = (d[:, 0] * rhs[1] - d[:, 1] * rhs[0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        t_best = np.where(hit & (t < t_best), t, t_best)
    return t_best


def bearing_bin(angles, bins: int) -> np.ndarray:
    """The bin (int array) of each bearing (rad, any range) among ``bins`` equal sectors of the circle, bin 0
    starting at -pi."""
    a = np.asarray(angles, dtype=float)
    return np.floor((a + np.pi) / (2 * np.pi) * bins).astype(int) % bins


def bearing_bin_centres(bins: int) -> np.ndarray:
    """(bins,) the centre bearing (rad) of each bin of :func:`bearing_bin`."""
    return (np.arange(bins) + 0.5) / bins * 2 * np.pi - np.pi
