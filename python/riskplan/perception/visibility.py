"""What the sensor saw, and the space it did not: unknown space as obstacles.

A perceived map that lists only the obstacles found in the cloud calls every
other place free, including the shadow behind each obstacle and everything
past the sensor's range. On a cluttered field two captures leave whole rocks
in such shadows, and a plan on the perceived map drives through them. So the
pipeline also marks the space no capture saw, and the perceived scenario
carries it as obstacles (the "unknown is occupied" rule of occupancy-grid
navigation).

**Seen space.** A return (a cloud point below the obstacle band's top) at
distance d and bearing b from a sensor origin shows that the ray from that
origin was free up to d. Where the capture of each point is known (the drive's
captures, :func:`riskplan.perception.explore.explore`, a single capture), a
point counts for its own origin only: the line from another origin to it may
cross a rock that origin never saw, which no detected footprint would cut, and
that rock would be marked free. Where it is not known (one merged cloud), a
point counts for every origin that no detected footprint hides it from. Either
way it counts only if d <= (the distance to the first detected footprint along
b) + ``surface_tol_m``. (The first thing a ray meets is visible from its
origin, so an occluder is a detected obstacle unless it gave too few points.) Per
origin and per bearing bin (``bearing_bins`` over 360 degrees), the farthest
such return, cut at the first detected footprint along its own bearing, is
one seen ray; every grid cell (``cell_m``) a seen ray crosses is seen,
except a cell that holds a return from the obstacle band: occupied evidence
wins over free, as in an occupancy grid. So the cells of an obstacle's seen
surface stay unknown, and a footprint that underfits its points (a circle
through a half-seen triangle, one circle over two merged rocks) is covered
there too.

**Which evidence is more precise.** A stereo return's depth error grows with
the square of its range (sigma = k range^2, the sigma rule's ``k_range``), so
a rock seen from 6 m scatters returns 0.1-0.3 m in front of its face, into
free space; a closer capture then sees that space free, precisely. Where the
capture of each point is known (``perceive(..., capture=...)``, as
:func:`riskplan.perception.explore.explore` and a single capture give it), the
occupied evidence of a cell is overruled by a seen ray that crosses it
confidently (it runs on for three of its end's depth sigma plus a cell) and
whose end is at least ``overrule_ratio`` times more precise than the cell's
most precise return. Returns of one capture never overrule each other that
way (its rays through a return's cell end further out, so less precisely), so
a single capture, or a merged cloud whose captures are not known, keeps
"occupied wins".

**Unknown regions.** The cells of the workspace that were not seen (the
inside of a detected obstacle included: a polygon may overlap a footprint,
which costs nothing and keeps the polygons few), in connected groups of at
least ``min_region_m2``, minus the cells within the rover radius plus
``keep_clear_m`` of the start and the goal (the rover stands on the start,
and the goal must be reachable), become convex polygons. A group whose
convex hull reaches no further than ``max_overreach_m`` into seen space is
one polygon; otherwise it is split in two across its longer side,
recursively. Where that takes more than ``max_regions`` polygons (a ragged
edge of the sensor's range, say), the overreach allowed grows by one cell at
a time, up to ``overreach_limit_m``: fewer, larger polygons that cover more
seen space, never less unknown space. Each polygon covers its cells (its
vertices are reduced to ``max_vertices`` by extending edges, never by cutting
corners) and gets ``sigma_m``: the uncertainty of where seen space ends (the
grid and the range noise), not of where an obstacle is.

Units: metres, square metres; bearings in radians from +x.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from riskplan import _core
from riskplan.option_table import OptionTable, option
from riskplan.risk.grid import cell_centres, grid_shape
from riskplan.perception.rays import bearing_bin, bearing_bin_centres, ray_circle, ray_polygon


@dataclass(frozen=True)
class UnknownSpaceOptions(OptionTable):
    enabled: bool = option(True, "", "-", "False: the perceived map lists the detected obstacles only")
    cell_m: float = option(0.1, "(0, inf)", "m", "grid cell of the seen / unknown map")
    bearing_bins: int = option(3600, "[8, 1000000]", "-", "seen rays per sensor origin (3600: one per 0.1 degree)")
    surface_tol_m: float = option(0.15, "[0, inf)", "m",
                                  "a return this far past the first detected footprint still counts")
    min_region_m2: float = option(0.05, "(0, inf)", "m^2",
                                  "smaller unknown groups are gaps between rays, not hidden space")
    max_overreach_m: float = option(0.15, "[0, inf)", "m", "how far a polygon may reach into seen space")
    max_regions: int = option(48, "[1, 100000]", "-", "above this many polygons the overreach grows (each obstacle "
                                                      "costs planning time)")
    overreach_limit_m: float = option(0.5, "[0, inf)", "m", "... up to this (>= max_overreach_m)")
    max_vertices: int = option(8, "[4, 1000]", "-", "vertices per polygon")
    sigma_m: float = option(0.05, "(0, inf)", "m", "boundary uncertainty given to each unknown polygon")
    keep_clear_m: float = option(0.2, "[0, inf)", "m", "cleared around start and goal beyond the rover radius")
    overrule_ratio: float = option(2.0, "[1, inf)", "-",
                                   "free evidence this many times more precise overrules a return's cell")

    def cross_checks(self):
        if not self.overreach_limit_m >= self.max_overreach_m:
            return [f"overreach_limit_m ({self.overreach_limit_m}) must be >= max_overreach_m ({self.max_overreach_m})"]
        return []


@dataclass(frozen=True)
class Visibility:
    """The seen rays of each sensor origin: along ``bearings[i, j]`` (rad) free from ``origins[i]`` up to
    ``ranges[i, j]`` (m); NaN bearings are bins without returns. ``hits``: obstacle-band returns, whose
    cells are not free unless more precise free evidence overrules them (module docstring).
    ``depth_noise_per_m2``: the stereo depth sigma per squared range (1/m), k in sigma = k range^2.
    ``hit_noise``: each hit's depth sigma (m) from its own capture; inf where its capture is not known."""

    origins: np.ndarray      # (k, 2) m
    bearings: np.ndarray     # (k, bins) rad
    ranges: np.ndarray       # (k, bins) m
    hits: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))   # (h, 2) m
    hit_noise: np.ndarray | None = None    # (h,) m; None: every capture unknown (inf)
    depth_noise_per_m2: float = 0.0        # 1/m
    overrule_ratio: float = 2.0            # -

    def seen_mask(self, workspace, cell: float) -> np.ndarray:
        """(nx, ny) bool over the workspace (width, height) m from (0, 0): the cells a seen ray crosses, less
        those holding a return that no more precise seen ray overrules; cell [i, j] spans
        [i, i + 1] x [j, j + 1] * cell."""
        nx, ny = grid_shape(workspace, cell)
        mask = np.zeros((nx, ny), dtype=bool)
        free_noise = np.full((nx, ny), np.inf)   # per cell, the depth sigma of the most precise confident ray (m)
        step = 0.5 * cell
        k = self.depth_noise_per_m2
        for o, bear, rng in zip(self.origins, self.bearings, self.ranges):
            ok = np.isfinite(bear) & (rng > 0)
            bear, rng = bear[ok], rng[ok]
            n = np.ceil(rng / step).astype(int) + 1
            ray = np.repeat(np.arange(len(rng)), n)
            t = np.minimum((np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) * step, rng[ray])
            x = o[0] + t * np.cos(bear[ray])
            y = o[1] + t * np.sin(bear[ray])
            i, j = np.floor(x / cell).astype(int), np.floor(y / cell).astype(int)
            inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
            mask[i[inside], j[inside]] = True
            end_noise = k * rng[ray] ** 2
            sure = inside & (t <= rng[ray] - 3.0 * end_noise - cell)   # the ray surely ran on past this cell
            np.minimum.at(free_noise, (i[sure], j[sure]), end_noise[sure])
        if len(self.hits):
            i, j = np.floor(self.hits[:, 0] / cell).astype(int), np.floor(self.hits[:, 1] / cell).astype(int)
            inside = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
            hit_noise = np.full((nx, ny), -1.0)   # per cell with returns, its most precise return's sigma (m)
            noise = np.full(len(self.hits), np.inf) if self.hit_noise is None else self.hit_noise
            hit_noise[i[inside], j[inside]] = np.inf
            np.minimum.at(hit_noise, (i[inside], j[inside]), noise[inside])
            overruled = np.isfinite(hit_noise) & (free_noise * self.overrule_ratio <= hit_noise)
            mask[(hit_noise >= 0) & ~overruled] = False
        return mask


def _first_hits(origin: np.ndarray, directions: np.ndarray, footprints) -> np.ndarray:
    first = np.full(len(directions), np.inf)
    for f in footprints:
        if f.kind == "circle":
            t = ray_circle(origin, directions, np.asarray(f.center), f.radius)
        else:
            t = ray_polygon(origin, directions, np.asarray(f.vertices))
        first = np.minimum(first, t)
    return first


def _unit(angle: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(angle), np.sin(angle)], axis=1)


def compute_visibility(points_xy: np.ndarray, origins_xy: np.ndarray, footprints,
                       options: UnknownSpaceOptions = UnknownSpaceOptions(), on_obstacle=None, capture=None,
                       depth_noise_per_m2: float = 0.0) -> Visibility:
    """Seen rays from the returns points_xy (N, 2) m, origins_xy (k, 2) m and the detected
    footprints (objects with kind, center, radius, vertices). on_obstacle (N,) bool: the returns from
    the obstacle band, whose cells are occupied. capture (N,) int: the origin each return came from, or None
    (not known: then every return counts for every origin it is not hidden from by a detected footprint);
    depth_noise_per_m2 (1/m): k in the depth sigma k range^2."""
    nb = options.bearing_bins
    centres = bearing_bin_centres(nb)
    pts = np.asarray(points_xy, dtype=float)
    origins = np.asarray(origins_xy, dtype=float)
    bearings = np.full((len(origins), nb), np.nan)
    ranges = np.zeros((len(origins), nb))
    own_capture = None if capture is None else np.asarray(capture)
    for i, o in enumerate(origins):
        first = _first_hits(o, _unit(centres), footprints)
        # a return shows free space only along the ray of the capture that saw it: counted for another origin, the
        # line to it may cross a rock that origin never saw (no detected footprint to cut it), marking the rock free
        mine = slice(None) if own_capture is None else np.flatnonzero(own_capture == i)
        rel = pts[mine] - o
        d = np.hypot(rel[:, 0], rel[:, 1])
        ang = np.arctan2(rel[:, 1], rel[:, 0])
        b = bearing_bin(ang, nb)
        ok = d <= first[b] + options.surface_tol_m
        if not ok.any():
            continue
        farthest = np.full(nb, -1.0)                        # per bin, the farthest counted return: O(N), no sort
        np.maximum.at(farthest, b[ok], d[ok])
        idx = np.full(nb, -1)
        pick = np.flatnonzero(ok & (d == farthest[b]))
        idx[b[pick]] = pick
        last = idx[idx >= 0]
        own = _first_hits(o, _unit(ang[last]), footprints)  # cut at a footprint on the return's own bearing
        bearings[i, b[last]] = ang[last]
        ranges[i, b[last]] = np.minimum(d[last], own)
    band = np.asarray(on_obstacle, dtype=bool) if on_obstacle is not None else np.zeros(len(pts), dtype=bool)
    hits = pts[band]
    hit_noise = None
    if capture is not None:
        own = origins[np.asarray(capture)[band]]
        hit_noise = depth_noise_per_m2 * np.sum((hits - own) ** 2, axis=1)
    return Visibility(origins, bearings, ranges, hits, hit_noise, float(depth_noise_per_m2), options.overrule_ratio)


@dataclass(frozen=True)
class UnknownRegion:
    vertices: np.ndarray     # (n, 2) m, counter-clockwise, convex
    unknown_m2: float        # unknown area it covers (m^2)


def _cover_simplify(v: np.ndarray, max_vertices: int) -> np.ndarray:
    """A convex polygon with at most max_vertices that contains the convex polygon v (n, 2, counter-clockwise):
    repeatedly drop the edge whose neighbours, extended to meet, add the least area."""
    v = np.asarray(v, dtype=float)
    while len(v) > max_vertices:
        n = len(v)
        best, best_area, best_pt = None, np.inf, None
        for i in range(n):
            p0, p1, p2, p3 = v[i - 1], v[i], v[(i + 1) % n], v[(i + 2) % n]
            d1, d2 = p1 - p0, p3 - p2
            den = d1[0] * d2[1] - d1[1] * d2[0]
            if den <= 1e-12:          # the neighbours do not meet beyond this edge
                continue
            w = p2 - p0
            s = (w[0] * d2[1] - w[1] * d2[0]) / den
            q = p0 + s * d1           # the extended neighbours meet here
            area = 0.5 * abs((p2 - p1)[0] * (q - p1)[1] - (p2 - p1)[1] * (q - p1)[0])
            if area < best_area:
                best, best_area, best_pt = i, area, q
        if best is None:
            break
        i = best
        j = (i + 1) % n
        v = np.array([best_pt if k == i else v[k] for k in range(n) if k != j])
    return v


def _hull_of_cells(cells: np.ndarray, cell: float):
    """Vertices (n, 2) counter-clockwise of the convex hull of the squares of cells (m, 2) [ix, iy]; None if flat."""
    corners = (cells[:, None, :] + np.array([[0, 0], [1, 0], [0, 1], [1, 1]])[None]).reshape(-1, 2) * cell
    try:
        hull = ConvexHull(corners)
    except (QhullError, ValueError):
        return None
    return corners[hull.vertices]


def _pieces(cells: np.ndarray, cell: float, reach: np.ndarray, overreach: float, options: UnknownSpaceOptions,
            keep_out, out: list) -> None:
    """Convex polygons covering cells (m, 2) [ix, iy]; reach (nx, ny): each cell's distance (m) to unknown space."""
    if len(cells) == 1:
        out.append(UnknownRegion(cells[0] * cell + np.array([[0, 0], [1, 0], [1, 1], [0, 1]]) * cell, cell * cell))
        return
    hull = _hull_of_cells(cells, cell)
    if hull is not None:
        poly = _cover_simplify(hull, options.max_vertices)
        shape = _core.ConvexPolygon(list(poly))   # the planners' own signed distance
        if all(shape.signed_distance(np.asarray(c, dtype=float)) > r for c, r in keep_out) and \
                _reach_inside(poly, cell, reach) <= overreach + 1e-9:
            out.append(UnknownRegion(poly, len(cells) * cell * cell))
            return
    span = cells.max(axis=0) - cells.min(axis=0)
    axis = int(np.argmax(span))
    cut = cells.min(axis=0)[axis] + (span[axis] + 1) // 2
    for side in (cells[cells[:, axis] < cut], cells[cells[:, axis] >= cut]):
        if len(side) == 0:
            continue
        lo = side.min(axis=0)
        grid = np.zeros(tuple(side.max(axis=0) - lo + 1), dtype=bool)
        grid[tuple((side - lo).T)] = True
        labels, n = ndimage.label(grid)
        for k in range(1, n + 1):
            _pieces(np.argwhere(labels == k) + lo, cell, reach, overreach, options, keep_out, out)


def _reach_inside(poly: np.ndarray, cell: float, reach: np.ndarray) -> float:
    """The largest distance to unknown space (m) of the cells whose centre lies inside the convex polygon."""
    lo = np.maximum(np.floor(poly.min(axis=0) / cell).astype(int), 0)
    hi = np.minimum(np.ceil(poly.max(axis=0) / cell).astype(int), reach.shape)
    if np.any(hi <= lo):
        return 0.0
    ix, iy = np.meshgrid(np.arange(lo[0], hi[0]), np.arange(lo[1], hi[1]), indexing="ij")
    c = (np.stack([ix, iy], axis=-1) + 0.5) * cell
    inside = np.ones(ix.shape, dtype=bool)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        e = b - a
        inside &= e[0] * (c[..., 1] - a[1]) - e[1] * (c[..., 0] - a[0]) >= -1e-9
    return float(reach[ix[inside], iy[inside]].max()) if inside.any() else 0.0


def unknown_regions(visibility: Visibility, workspace, keep_out,
                    options: UnknownSpaceOptions = UnknownSpaceOptions()) -> tuple:
    """Convex polygons covering the unknown space of the workspace (width, height) m, from (0, 0).
    keep_out: [(centre (2,), radius m)] discs no polygon may enter (start and goal)."""
    cell = options.cell_m
    unknown = ~visibility.seen_mask(workspace, cell)
    reach = ndimage.distance_transform_edt(~unknown) * cell if unknown.any() else np.full(unknown.shape, np.inf)
    centres = cell_centres(workspace, cell, indexing="ij")
    for c, r in keep_out:   # cells whose square comes within r of c
        nearest = np.clip(np.asarray(c, dtype=float), centres - 0.5 * cell, centres + 0.5 * cell)
        unknown &= np.linalg.norm(nearest - np.asarray(c, dtype=float), axis=-1) > r
    labels, n = ndimage.label(unknown)
    min_cells = options.min_region_m2 / (cell * cell)
    groups = [cells for cells in (np.argwhere(labels == k) for k in range(1, n + 1)) if len(cells) >= min_cells]
    overreach = options.max_overreach_m
    while True:
        out: list = []
        for cells in groups:
            _pieces(cells, cell, reach, overreach, options, keep_out, out)
        if len(out) <= options.max_regions or overreach + cell > options.overreach_limit_m + 1e-9:
            return tuple(out)
        overreach += cell
