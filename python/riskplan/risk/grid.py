"""The RiskMap (paper eq. 3) sampled on regular grids of the workspace.

Two samplings, for two uses:

- :func:`risk_grid`: at the grid *lines* 0, h, 2h, ... up to the workspace's
  extent, for drawing a heat map whose edges are the workspace's;
- :func:`risk_cells`: at the *centres* of square cells of side h covering
  the workspace from (0, 0), row 0 at the bottom (y up), for occupancy grids
  (``nav_msgs/OccupancyGrid``, nav2's map_server).

and shortest paths over such cell grids (:func:`grid_graph`, :func:`grid_path`, for scipy.sparse.csgraph),
which the next-best-view search and the drive's costmap peer share.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix

from riskplan.errors import RiskplanError
from riskplan.scenario.model import Scenario


def _check(resolution: float) -> None:
    if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
        raise RiskplanError(f"resolution: expected a cell size > 0 (m), got {resolution!r}")


def risk_grid(scenario: Scenario, resolution: float = 0.02):
    """RiskMap at the grid lines: (xs (nx,), ys (ny,), risk (ny, nx)), metres, risk in [0, 1]."""
    _check(resolution)
    width, height = scenario.workspace
    xs = np.arange(0.0, width + 1e-9, resolution)
    ys = np.arange(0.0, height + 1e-9, resolution)
    X, Y = np.meshgrid(xs, ys)
    risk = scenario.risk_map(np.stack([X.ravel(), Y.ravel()], axis=1)).reshape(X.shape)
    return xs, ys, risk


def grid_shape(workspace, resolution: float) -> tuple:
    """(nx, ny): square cells of side ``resolution`` (m) covering the workspace (width, height) m from (0, 0)."""
    _check(resolution)
    return tuple(max(1, math.ceil(float(w) / resolution - 1e-9)) for w in workspace)


def cell_centres(workspace, resolution: float, indexing: str = "xy") -> np.ndarray:
    """Centres (m) of the cells of :func:`grid_shape`, the one grid of the workspace every module samples:
    cell (i, j) spans [i, i + 1] x [j, j + 1] * resolution. ``indexing`` "xy": (ny, nx, 2), row j = y from the
    bottom (images, OccupancyGrid, map_server); "ij": (nx, ny, 2), [i, j] = x, y (the perception grids)."""
    if indexing not in ("xy", "ij"):
        raise ValueError(f"cell_centres: indexing must be 'xy' or 'ij', got {indexing!r}")
    nx, ny = grid_shape(workspace, resolution)
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * resolution, (np.arange(ny) + 0.5) * resolution, indexing=indexing)
    return np.stack([X, Y], axis=-1)


def risk_cells(scenario: Scenario, resolution: float) -> np.ndarray:
    """RiskMap at the cell centres of :func:`cell_centres`, (ny, nx), row 0 at the bottom."""
    c = cell_centres(scenario.workspace, resolution)
    return scenario.risk_map(c.reshape(-1, 2)).reshape(c.shape[:2])


_NEIGHBOURS = [(1, 0), (0, 1), (1, 1), (1, -1)]   # each undirected 8-neighbour pair once


def grid_graph(passable: np.ndarray, cost: np.ndarray, cell: float):
    """Sparse symmetric graph (scipy CSR) over an (nx, ny) grid's cells (C-order indices) for
    scipy.sparse.csgraph's shortest paths: passable 8-neighbours, weighted by the step length (m, ``cell`` m
    cells) times the mean of the two cells' cost factors (``cost`` (nx, ny), >= 0)."""
    nx, ny = passable.shape
    index = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, weights = [], [], []
    for di, dj in _NEIGHBOURS:
        a = (slice(0, nx - di), slice(max(0, -dj), ny - max(0, dj)))
        b = (slice(di, nx), slice(max(0, dj), ny - max(0, -dj)))
        ok = passable[a] & passable[b]
        step = cell * np.hypot(di, dj)
        rows.append(index[a][ok])
        cols.append(index[b][ok])
        weights.append(step * 0.5 * (cost[a][ok] + cost[b][ok]))
    r, c, w = (np.concatenate(v) for v in (rows, cols, weights))
    n = nx * ny
    return coo_matrix((np.r_[w, w], (np.r_[r, c], np.r_[c, r])), shape=(n, n)).tocsr()


def grid_path(predecessors: np.ndarray, target: int) -> list:
    """The cells (flat indices) from a shortest-path tree's source to ``target``, from csgraph's predecessors."""
    path = [target]
    while predecessors[path[-1]] >= 0:
        path.append(int(predecessors[path[-1]]))
    return path[::-1]
