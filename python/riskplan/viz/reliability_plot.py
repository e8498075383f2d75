"""The reliability diagram: each validated plan's predicted risk against its
Monte Carlo collision rate, for R_traj and for collision_probability side by
side, with the goal's band max(0.02, 25%) around the diagonal and the binned
means (riskplan.evaluation.reliability)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from riskplan.evaluation.reliability import ABS_TOLERANCE, PREDICTORS, REL_TOLERANCE  # noqa: E402
from riskplan.viz.figure_file import save_figure  # noqa: E402

FLOOR = 1e-4  # zero rates and risks are drawn here on the log axes


def save_reliability_figure(points: list, summary: dict, out) -> Path:
    """points: ReliabilityPoint list; summary: reliability_summary(points). One panel per predictor, log-log."""
    observed = np.array([p.mc_collision_rate for p in points])
    sources = sorted({p.source for p in points})
    colors = {src: plt.cm.tab10(i % 10) for i, src in enumerate(sources)}
    stage_marker = {"aorrt": "o", "scp": "s", "ipopt": "D"}
    fig, axes = plt.subplots(1, len(PREDICTORS), figsize=(6.2 * len(PREDICTORS), 5.8), squeeze=False)
    grid = np.logspace(np.log10(FLOOR), 0, 200)
    for ax, (key, label) in zip(axes[0], PREDICTORS):
        predicted = np.array([getattr(p, key) for p in points])
        band = np.maximum(ABS_TOLERANCE, REL_TOLERANCE * grid)
        ax.fill_betweenx(grid, np.maximum(grid - band, FLOOR), grid + band, color="0.9", label="goal: max(0.02, 25%)")
        ax.plot(grid, grid, color="0.4", lw=1, label="predicted = observed")
        for src in sources:  # colour: the results file; marker: the stage (o AO-RRT, s SCP)
            for stage in sorted({p.stage for p in points if p.source == src}):
                sel = np.array([p.source == src and p.stage == stage for p in points])
                ax.scatter(np.maximum(predicted[sel], FLOOR), np.maximum(observed[sel], FLOOR), s=22, alpha=0.75,
                           color=colors[src], marker=stage_marker.get(stage, "^"),
                           label=f"{Path(src).parent.name or src} ({stage})")
        bins = summary["predictors"][label]["bins"]
        ax.plot([max(b["mean_predicted"], FLOOR) for b in bins], [max(b["mean_observed"], FLOOR) for b in bins],
                "k--", lw=1.2, marker="x", label="mean per bin")
        s = summary["predictors"][label]
        rho = "n/a" if s["spearman"] is None else f"{s['spearman']:.2f}"
        ax.set(xscale="log", yscale="log", xlim=(FLOOR * 0.7, 1.4), ylim=(FLOOR * 0.7, 1.4),
               xlabel=f"predicted: {label}", ylabel="Monte Carlo collision rate",
               title=f"{label}: Spearman {rho}, {100 * s['within_goal']:.0f}% within the goal's band")
        ax.grid(True, which="both", alpha=0.25)
    axes[0][0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"Predicted risk against Monte Carlo collisions, {len(points)} plans (zeros drawn at {FLOOR:g})")
    fig.tight_layout()
    return save_figure(fig, out)
