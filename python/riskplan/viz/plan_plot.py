"""Planned trajectories over the risk map (obstacles with their uncertainty
bands), and the tracked disturbance ensemble of edges."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from riskplan.viz.risk_plot import draw_scenario  # noqa: E402
from riskplan.viz.figure_file import save_figure  # noqa: E402

STAGE_STYLE = {
    "aorrt": dict(color="tab:cyan", lw=1.6, ls="--", label="AO-RRT"),
    "scp": dict(color="tab:green", lw=2.2, ls="-", label="SCP"),
    "ipopt": dict(color="tab:purple", lw=2.0, ls="-.", label="Ipopt"),
}


def draw_trajectory(ax, dense, states=None, label=None, **style):
    dense = np.asarray(dense)
    line, = ax.plot(dense[:, 1], dense[:, 2], label=label, **style)
    if states is not None:
        s = np.asarray(states)
        ax.plot(s[:, 0], s[:, 1], "o", ms=2.5, color=line.get_color())
    return line


def draw_ensemble(ax, tracked, color="w", alpha=0.6):
    """tracked: (M, n + 1, 5) states of one edge under every disturbance."""
    for tr in np.asarray(tracked):
        ax.plot(tr[:, 0], tr[:, 1], color=color, lw=0.6, alpha=alpha)


def save_plan_figure(scenario, stages: dict, out, title: str = "", ensembles=None) -> Path:
    """stages: {"aorrt": plan, "scp": plan, ...} (objects with dense, states, metrics)."""
    width, height = scenario.workspace
    fig, ax = plt.subplots(figsize=(8.0, 8.0 * height / width + 0.6))
    draw_scenario(ax, scenario, resolution=0.03)
    for name, plan in stages.items():
        style = dict(STAGE_STYLE.get(name, dict(color="w", lw=1.5, label=name)))
        m = plan.metrics
        style["label"] = f"{style['label']}: R_traj {m['joint_collision_risk']:.3g}, effort {m['control_cost']:.3g}"
        draw_trajectory(ax, plan.dense, plan.states, **style)
    for tracked in ensembles or []:
        draw_ensemble(ax, tracked)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.85)
    ax.set_title(title or f"{scenario.name}: planned trajectories over the RiskMap")
    fig.tight_layout()
    return save_figure(fig, out, dpi=130)
