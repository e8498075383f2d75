"""The cloud seen from above, the recovered obstacles with their sigma bands,
and the true obstacles when known."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from riskplan.scenario.model import CircleObstacle, PolygonObstacle  # noqa: E402
from riskplan.scenario.outline import obstacle_outline  # noqa: E402
from riskplan.viz.figure_file import save_figure  # noqa: E402


def save_perception_figure(points, result, out, truth=None, origins=None, max_points: int = 200_000,
                           unknown=(), workspace=None, next_view=None) -> Path:
    """Top view; `unknown`: the unknown-space polygons (:class:`UnknownRegion`), drawn hatched grey;
    `workspace` (width, height) m: show only that area (default: the whole cloud); `next_view` (2,) m: where
    to capture next (:func:`riskplan.perception.next_view.next_best_view`), drawn as a star."""
    pts = np.asarray(points)
    if len(pts) > max_points:
        pts = pts[np.random.default_rng(0).choice(len(pts), max_points, replace=False)]
    h = result.ground.height(pts)
    fig, ax = plt.subplots(figsize=(9, 7))
    sc = ax.scatter(pts[:, 0], pts[:, 1], c=np.clip(h, -0.05, 0.6), s=0.3, cmap="viridis", rasterized=True)
    fig.colorbar(sc, ax=ax, label="height above the fitted ground (m)", fraction=0.035)
    for u in unknown:
        ax.add_patch(Polygon(u.vertices, closed=True, fc="0.5", ec="0.3", alpha=0.35, hatch="//", lw=0.5))
    for o in result.obstacles:
        f = o.footprint
        ob = CircleObstacle(f.center, f.radius, o.sigma) if f.kind == "circle" else PolygonObstacle(f.vertices, o.sigma)
        for off, style in ((o.sigma, dict(color="tab:red", ls="--", lw=0.8)), (0.0, dict(color="tab:red", lw=1.6)),
                           (-o.sigma, dict(color="tab:red", ls=":", lw=0.8))):
            line = obstacle_outline(ob, off)
            ax.plot(line[:, 0], line[:, 1], **style)
        ax.text(f.center[0], f.center[1], f"σ={o.sigma:.2f}", fontsize=7, color="k", ha="center")
    if truth is not None:
        for t in truth.obstacles:
            line = obstacle_outline(t, 0.0)
            ax.plot(line[:, 0], line[:, 1], color="w", lw=1.0, alpha=0.9)
    if origins is not None:
        o = np.atleast_2d(origins)
        ax.plot(o[:, 0], o[:, 1], "k^", ms=8, label="sensor")
    if next_view is not None:
        ax.plot(next_view[0], next_view[1], "*", color="tab:orange", mec="k", ms=14, label="next best view")
    if workspace is not None:
        ax.set_xlim(0.0, workspace[0])
        ax.set_ylim(0.0, workspace[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{len(result.obstacles)} obstacles (red: footprint and ±σ)"
                 + (f", {len(unknown)} unknown-space polygons (hatched)" if len(unknown) else "")
                 + (", white: truth" if truth else "") + (", star: next best view" if next_view is not None else ""))
    fig.tight_layout()
    return save_figure(fig, out)
