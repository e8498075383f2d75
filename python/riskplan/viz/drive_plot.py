"""A drive in one picture, and as an animation.

- :func:`save_drive_figure`: the true world (grey, with its sigma bands), the final map the rover planned on
  (red outlines; unknown space hatched), every plan it adopted faded by age (the newest darkest; views dashed),
  the true path on the plant (solid) and the believed one (dotted), and the capture origins.
- :func:`save_unknown_crossing_figure`: the first route that ran through unknown space, on the map it was planned
  on, with its committed prefix to point R; beside it the final map and the true path.
- :func:`save_drive_animation`: one frame per cycle: the map of that cycle, the route then ahead, the path so far
  and the rover's true and believed poses. A GIF through matplotlib's Pillow writer, or an MP4 where ffmpeg is
  present and the file ends in .mp4.

Units: metres.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from riskplan.errors import RiskplanError  # noqa: E402
from riskplan.scenario.loader import scenario_from_dict  # noqa: E402
from riskplan.scenario.outline import obstacle_outline  # noqa: E402
from riskplan.viz.figure_file import save_figure  # noqa: E402

_STATUS_COLOUR = {"reached": "tab:green", "collided": "tab:red"}


def _draw_world(ax, world):
    for o in world.obstacles:
        nominal = obstacle_outline(o, 0.0)
        ax.fill(nominal[:, 0], nominal[:, 1], color="0.55", alpha=0.8, lw=0)
        band = obstacle_outline(o, o.sigma)
        ax.plot(band[:, 0], band[:, 1], color="0.45", lw=0.5, ls=":")


def _draw_map(ax, doc):
    if not doc:
        return
    scenario = scenario_from_dict(doc, source="drive map")
    for o in scenario.obstacles:
        line = obstacle_outline(o, 0.0)
        if o.kind == "unknown":
            ax.add_patch(Polygon(line[:-1], closed=True, fc="0.8", ec="0.6", alpha=0.35, hatch="//", lw=0.4))
        else:
            ax.plot(line[:, 0], line[:, 1], color="tab:red", lw=1.1)
            band = obstacle_outline(o, o.sigma)
            ax.plot(band[:, 0], band[:, 1], color="tab:red", lw=0.6, ls="--")


def _frame(ax, world, title):
    width, height = world.workspace
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    goal = world.goal
    ax.add_patch(plt.Circle(goal[:2], world.goal_tolerance_position, fill=False, color="tab:blue", lw=1))
    ax.plot(*world.start[:2], "o", color="tab:green", mec="k", ms=7)
    ax.plot(*goal[:2], "o", color="tab:blue", mec="k", ms=7)


def _title(result) -> str:
    s = result.summary
    t = f"{s['time_to_goal_s']:.0f} s" if s.get("time_to_goal_s") is not None else "-"
    return (f"{result.planner}: {result.status}, time to goal {t}, {s['distance_m']:.1f} m driven, "
            f"{s['replans']} replans, {s['path_flips']} flips")


def _draw_true_path(ax, result):
    true = result.true_path
    ax.plot(true[:, 1], true[:, 2], color=_STATUS_COLOUR.get(result.status, "tab:orange"), lw=2.0, label="true path")


def _finish(ax, world, result):
    """The final map's legend entry, the frame with the drive's title, the legend."""
    ax.plot([], [], color="tab:red", label="final map (hatched: unknown)")
    _frame(ax, world, _title(result))
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)


def save_drive_figure(result, out) -> Path:
    """The figure of a riskplan.driving.DriveResult (module docstring) to ``out`` (PNG, PDF or SVG)."""
    world = scenario_from_dict(result.world, source="drive world")
    width, height = world.workspace
    fig, ax = plt.subplots(figsize=(9.0, 9.0 * height / width + 0.8))
    _draw_world(ax, world)
    _draw_map(ax, result.final_map)
    n = len(result.plans)
    for i, p in enumerate(result.plans):
        d = np.asarray(p["dense"])
        ax.plot(d[:, 1], d[:, 2], color="tab:purple", lw=1.0, alpha=0.15 + 0.75 * (i + 1) / max(n, 1),
                ls="--" if p["goal"] == "view" else "-")
    _draw_true_path(ax, result)
    believed = result.believed_path
    ax.plot(believed[:, 1], believed[:, 2], "k:", lw=1.0, label="believed path")
    if result.captures:
        origins = np.array([c.true_origin for c in result.captures])
        ax.plot(origins[:, 0], origins[:, 1], "^", color="tab:cyan", ms=3, mec="none", label="captures")
    ax.plot([], [], color="tab:purple", label="plans (older fainter; views dashed)")
    _finish(ax, world, result)
    fig.tight_layout()
    return save_figure(fig, out, dpi=130)


def first_unknown_crossing(result):
    """(plan index, cycle index) of the first adopted plan whose route ran through unknown space (its cycle's
    ``plan_info["unknown_m"]`` > 0 m), or None."""
    for i, plan in enumerate(result.plans):
        k = int(plan["cycle"])
        info = result.cycles[k].get("plan_info") or {}
        if (info.get("unknown_m") or 0.0) > 0.0 and k < len(result.maps):
            return i, k
    return None


def save_unknown_crossing_figure(result, out) -> Path | None:
    """Optimism in two panels (issue #40): left, the map of the first cycle whose adopted route ran through
    unknown space (hatched), that route (thin) and its committed prefix to point R (thick, ending at the dot:
    seen-free space only); right, the final map and the true path. ``out``: PNG, PDF or SVG; None (nothing
    written) when no adopted route crossed unknown space."""
    found = first_unknown_crossing(result)
    if found is None:
        return None
    i, k = found
    world = scenario_from_dict(result.world, source="drive world")
    width, height = world.workspace
    fig, axes = plt.subplots(1, 2, figsize=(13.0, 6.5 * height / width + 0.9))
    rec, dense = result.cycles[k], np.asarray(result.plans[i]["dense"])
    ax = axes[0]
    _draw_world(ax, world)
    _draw_map(ax, result.maps[k])
    ax.plot(dense[:, 1], dense[:, 2], color="tab:purple", lw=1.0, label="route (may cross unknown space)")
    end = rec.get("commit_end")
    if isinstance(end, dict):
        committed = dense[dense[:, 0] <= end["t"] + 1e-9]
        ax.plot(committed[:, 1], committed[:, 2], color="tab:purple", lw=3.0, label="committed prefix")
        ax.plot(*end["state"][:2], "o", color="tab:purple", mec="k", ms=6, label="point R")
    info = rec.get("plan_info") or {}
    _frame(ax, world, f"cycle {k}: {info.get('unknown_m', 0.0):.1f} m of the route in unknown space")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    ax = axes[1]
    _draw_world(ax, world)
    _draw_map(ax, result.final_map)
    _draw_true_path(ax, result)
    _finish(ax, world, result)
    fig.tight_layout()
    return save_figure(fig, out, dpi=110)


def save_drive_animation(result, out, fps: int = 4) -> Path:
    """One frame per cycle (module docstring) to ``out`` (.gif, or .mp4 with ffmpeg)."""
    from matplotlib import animation

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix == ".mp4":
        if not animation.FFMpegWriter.isAvailable():
            raise RiskplanError(f"{out}: writing MP4 needs ffmpeg on the PATH; write a .gif instead")
        writer = animation.FFMpegWriter(fps=fps)
    elif suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        raise RiskplanError(f"{out}: an animation is a .gif or an .mp4, got {out.suffix or 'no suffix'}")
    world = scenario_from_dict(result.world, source="drive world")
    width, height = world.workspace
    fig, ax = plt.subplots(figsize=(7.0, 7.0 * height / width + 0.6))
    true = result.true_path
    plan_times = np.array([p["t"] for p in result.plans])

    def draw(k):
        ax.clear()
        c = result.cycles[k]
        _draw_world(ax, world)
        _draw_map(ax, result.maps[k] if k < len(result.maps) else {})
        current = np.flatnonzero(plan_times <= c["t"] + 1e-9)
        if len(current):
            d = np.asarray(result.plans[current[-1]]["dense"])
            ahead = d[d[:, 0] >= c["t"] - 1e-9]
            ax.plot(ahead[:, 1], ahead[:, 2], color="tab:purple", lw=1.2)
        upto = true[true[:, 0] <= c["t"] + 1e-9]
        ax.plot(upto[:, 1], upto[:, 2], color="tab:orange", lw=1.8)
        ax.plot(*c["true_pose"][:2], "o", color="tab:orange", mec="k", ms=6)
        ax.plot(*c["believed_pose"][:2], "x", color="k", ms=6)
        p = c.get("predicted_collision_probability")
        _frame(ax, world, f"t = {c['t']:.0f} s, {c['plan_status']}"
                          + (f", P(collision) {p:.2g}" if p is not None else ""))

    with writer.saving(fig, str(out), dpi=80):
        for k in range(len(result.cycles)):
            draw(k)
            writer.grab_frame()
    plt.close(fig)
    return out


__all__ = ["first_unknown_crossing", "save_drive_animation", "save_drive_figure", "save_unknown_crossing_figure"]
