"""The RiskMap of a scenario as a heat map with obstacles, their +-sigma
bands, start and goal."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from riskplan.risk.grid import risk_grid  # noqa: E402
from riskplan.scenario.outline import obstacle_outline  # noqa: E402
from riskplan.scenario.model import Scenario  # noqa: E402
from riskplan.viz.figure_file import save_figure  # noqa: E402


def draw_scenario(ax, scenario: Scenario, resolution: float = 0.02, risk_alpha: float = 1.0, colorbar: bool = True):
    """Draw the risk map, obstacles (nominal boundary, +-sigma band), start and goal on `ax`."""
    xs, ys, risk = risk_grid(scenario, resolution)
    im = ax.imshow(risk, origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]), cmap="magma_r",
                   vmin=0.0, vmax=1.0, alpha=risk_alpha, interpolation="bilinear")
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label="RiskMap (eq. 3)", fraction=0.035, pad=0.02)
    for i, o in enumerate(scenario.obstacles):
        outer, inner = obstacle_outline(o, o.sigma), obstacle_outline(o, -o.sigma)
        ax.fill(outer[:, 0], outer[:, 1], color="tab:red", alpha=0.18, lw=0)
        ax.plot(outer[:, 0], outer[:, 1], color="tab:red", lw=0.8, ls="--")
        ax.plot(inner[:, 0], inner[:, 1], color="tab:red", lw=0.6, ls=":")
        nominal = obstacle_outline(o, 0.0)
        ax.fill(nominal[:, 0], nominal[:, 1], color="0.35", alpha=0.9, lw=0)
        ax.plot(nominal[:, 0], nominal[:, 1], color="k", lw=1.0)
        c = nominal[:-1].mean(axis=0)
        ax.text(c[0], c[1], f"σ={o.sigma:g}", color="w", ha="center", va="center", fontsize=7)
    for state, label, color in ((scenario.start, "start", "tab:green"), (scenario.goal, "goal", "tab:blue")):
        ax.plot(state[0], state[1], "o", color=color, ms=7, mec="k")
        ax.annotate(label, state[:2], textcoords="offset points", xytext=(6, 6), fontsize=8)
    goal_circle = plt.Circle(scenario.goal[:2], scenario.goal_tolerance_position, fill=False, color="tab:blue", lw=1)
    ax.add_patch(goal_circle)
    width, height = scenario.workspace
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def save_risk_map(scenario: Scenario, out: Path, resolution: float = 0.02) -> Path:
    """Write the risk-map figure of `scenario` to `out` (PNG, PDF or SVG by extension)."""
    width, height = scenario.workspace
    fig, ax = plt.subplots(figsize=(8.0, 8.0 * height / width + 0.6))
    draw_scenario(ax, scenario, resolution)
    ax.set_title(f"{scenario.name}: RiskMap, nominal obstacles and ±σ bands")
    fig.tight_layout()
    return save_figure(fig, out, dpi=130)
