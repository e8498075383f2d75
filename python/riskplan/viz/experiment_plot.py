"""Figures of the experiment and the sweep: the planners' trajectories over
the risk map (as the paper's figure pair), the tracked disturbance ensemble
of an edge, planned risk against Monte Carlo collisions, and the Pareto
curve of control cost against risk."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from riskplan.experiments.case import stage_view  # noqa: E402
from riskplan.viz.figure_file import save_figure  # noqa: E402
from riskplan.viz.plan_plot import STAGE_STYLE, draw_ensemble, draw_trajectory  # noqa: E402
from riskplan.viz.risk_plot import draw_scenario  # noqa: E402

PLANNER_COLORS = ("tab:red", "tab:blue", "tab:orange", "tab:purple", "tab:brown")
RISK_FLOOR = 1e-6  # plotted in place of a zero risk on log axes


def _save(fig, out) -> Path:
    return save_figure(fig, out)


def save_trajectories_figure(scenario, panels: list, out, stages=("aorrt", "scp")) -> Path:
    """panels: [(title, representative record, [all records of that planner])].

    Each panel: the risk map with the uncertainty bands, every seed's final
    trajectory faint, and the representative seed's stages bold."""
    width, height = scenario.workspace
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=(6.2 * n, 6.2 * height / width + 0.9), squeeze=False)
    for ax, (title, rep, everyone) in zip(axes[0], panels):
        draw_scenario(ax, scenario, resolution=0.03, colorbar=False)
        for r in everyone:
            final = r["final_stage"]
            if final and r is not rep:
                d = np.asarray(r["stages"][final]["trajectory"]["dense"])
                ax.plot(d[:, 1], d[:, 2], color="0.3", lw=0.8, alpha=0.6)
        for name in stages:
            if name in rep["stages"] and rep["stages"][name]["metrics"]:
                v = stage_view(rep["stages"][name])
                style = dict(STAGE_STYLE.get(name, dict(color="w", lw=1.5, label=name)))
                style["label"] = (f"{style['label']} (seed {rep['seed']}): R_traj {v.metrics['joint_collision_risk']:.3g}, "
                                  f"cost {v.metrics['control_cost']:.3g}")
                draw_trajectory(ax, v.dense, v.states, **style)
        ax.plot([], [], color="0.3", lw=0.8, alpha=0.6, label="other seeds (final stage)")
        ax.legend(loc="lower right", fontsize=7, framealpha=0.85)
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def save_ensemble_figure(scenario, plan, ensembles: list, edge: int, out, title: str = "") -> Path:
    """The tracked disturbance ensemble: every edge of ``plan`` (dense, states, substeps) under all of M (left;
    ``ensembles``: riskplan.planning.ensemble.EdgeEnsemble per edge) and a zoom on edge ``edge`` (right)."""
    v = plan
    tracked_all = [(e.reference, e.tracked, e.cvar) for e in ensembles]
    width, height = scenario.workspace
    fig, (a, b) = plt.subplots(1, 2, figsize=(13.0, 6.2 * height / width + 0.9))
    draw_scenario(a, scenario, resolution=0.03, colorbar=False)
    for ref, tracked, _ in tracked_all:
        draw_ensemble(a, tracked, color="k", alpha=0.5)
    draw_trajectory(a, v.dense, v.states, color="tab:cyan", lw=1.0, ls="--", label="nominal")
    ref, tracked, cvar = tracked_all[edge]
    lo = np.minimum(ref[:, :2].min(0), tracked[..., :2].min((0, 1)))
    hi = np.maximum(ref[:, :2].max(0), tracked[..., :2].max((0, 1)))
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max() * 1.25 + 0.01  # a square around the edge
    lo, hi = centre - half, centre + half
    a.add_patch(plt.Rectangle(lo, *(hi - lo), fill=False, ec="yellow", lw=1.2))
    a.legend(loc="lower right", fontsize=8)
    a.set_title(title or "tracked ensemble of every edge under all of M", fontsize=10)
    draw_scenario(b, scenario, resolution=0.005, colorbar=True)
    for m, tr in enumerate(tracked):
        b.plot(tr[:, 0], tr[:, 1], lw=1.0, color=plt.cm.viridis(m / max(1, len(tracked) - 1)),
               label="tracked under each w in M" if m == 0 else None)
        b.plot(tr[-1, 0], tr[-1, 1], "o", ms=3, color=plt.cm.viridis(m / max(1, len(tracked) - 1)))
    b.plot(ref[:, 0], ref[:, 1], "k--", lw=1.4, label="nominal reference")
    b.set_xlim(lo[0], hi[0])
    b.set_ylim(lo[1], hi[1])
    spread = float(np.max(np.linalg.norm(tracked[:, -1, :2] - ref[-1, :2], axis=1)))
    b.set_title(f"edge {edge}: {len(tracked)} disturbances, {int(v.substeps[edge])} substeps; "
                f"end spread {100 * spread:.1f} cm, CVaR {cvar:.3g} m s", fontsize=9)
    b.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return _save(fig, out)


def save_montecarlo_figure(records: list, labels: list, out, stages=("aorrt", "scp")) -> Path:
    """Planned R_traj against the Monte Carlo collision rate (95% Wilson bars), one point per plan."""
    fig, ax = plt.subplots(figsize=(6.8, 4.8))
    markers = {"aorrt": "o", "scp": "s", "ipopt": "^"}
    for i, label in enumerate(labels):
        for stage in stages:
            pts = [(r["stages"][stage]["metrics"]["joint_collision_risk"], r["stages"][stage]["montecarlo"])
                   for r in records if r is not None and r["label"] == label and stage in r["stages"]
                   and "montecarlo" in r["stages"][stage]]
            if not pts:
                continue
            x = np.maximum([p[0] for p in pts], RISK_FLOOR)
            y = np.array([p[1]["collision_rate"] for p in pts])
            lo = np.clip(y - np.array([p[1]["ci95"][0] for p in pts]), 0.0, None)  # rounding can cross y
            hi = np.clip(np.array([p[1]["ci95"][1] for p in pts]) - y, 0.0, None)
            ax.errorbar(x, y, yerr=[lo, hi], fmt=markers.get(stage, "o"), ms=5, capsize=2,
                        color=PLANNER_COLORS[i % len(PLANNER_COLORS)],
                        mfc="none" if stage == "aorrt" else None, label=f"{label} {stage}")
    ax.set_xscale("log")
    ax.set_xlabel("planned joint collision risk R_traj (log)")
    ax.set_ylabel("Monte Carlo collision rate (true plant)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Does lower planned risk give fewer collisions?", fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def save_pareto_figure(points: list, out, title: str = "") -> Path:
    """points: [{"risk_weight", "control_cost", "joint_collision_risk", "mc_collision_rate" (or None)}], one per plan.

    Left: control cost against R_traj; right: against the Monte Carlo
    collision rate. Per-weight medians are joined; the non-dominated
    medians are ringed."""
    weights = sorted({p["risk_weight"] for p in points})
    cmap = plt.cm.viridis
    has_mc = any(p.get("mc_collision_rate") is not None for p in points)
    fig, axes = plt.subplots(1, 2 if has_mc else 1, figsize=(12.0 if has_mc else 6.5, 4.8), squeeze=False)
    for ax, key, xlabel, log in ((axes[0][0], "joint_collision_risk", "joint collision risk R_traj (log)", True),
                                 (axes[0][-1], "mc_collision_rate", "Monte Carlo collision rate", False))[:1 + has_mc]:
        med = []
        for i, w in enumerate(weights):
            c = cmap(i / max(1, len(weights) - 1))
            mine = [p for p in points if p["risk_weight"] == w and p.get(key) is not None]
            if not mine:
                continue
            x = np.array([p[key] for p in mine])
            y = np.array([p["control_cost"] for p in mine])
            ax.scatter(np.maximum(x, RISK_FLOOR) if log else x, y, color=c, alpha=0.35, s=14)
            med.append((float(np.median(x)), float(np.median(y)), w, c))
        xs = [max(m[0], RISK_FLOOR) if log else m[0] for m in med]
        ax.plot(xs, [m[1] for m in med], "k-", lw=1.0, alpha=0.6)
        for (x, y, w, c), xp in zip(med, xs):
            dominated = any(o[0] <= x and o[1] <= y and (o[0] < x or o[1] < y) for o in med)
            ax.scatter([xp], [y], color=c, s=60, edgecolors="k" if not dominated else "none", linewidths=1.5, zorder=3)
            ax.annotate(f"w={w:g}", (xp, y), textcoords="offset points", xytext=(5, 4), fontsize=8)
        if log:
            ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("control cost")
        ax.grid(alpha=0.3)
    axes[0][0].set_title(title or "risk–cost trade-off (medians joined; ringed = non-dominated)", fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def save_experiment_figures(scenario, result, out, stages=("aorrt", "scp")) -> dict:
    """Draw the figures of a finished experiment (riskplan.experiments.ExperimentResult) into folder ``out``:
    trajectories.png, ensemble.png, montecarlo.png (when the plans were validated). Returns {name: path}."""
    from riskplan.experiments.experiment import representative

    out = Path(out)
    done = [r for r in result.records if r is not None]
    files = {}
    if not done:
        return files
    panels = []
    for label in reversed(result.labels):  # the paper shows risk-aware first
        rep = representative(done, label)
        if rep is not None:
            panels.append((f"{label} AO-RRT, then SCP (median seed {rep['seed']} bold)", rep,
                           [r for r in done if r["label"] == label]))
    if panels:
        files["trajectories"] = save_trajectories_figure(scenario, panels, out / "trajectories.png", stages)
    ens = result.ensemble
    if ens is not None:
        rep = next(r for r in done if r["label"] == ens["label"] and r["seed"] == ens["seed"])
        files["ensemble"] = save_ensemble_figure(
            scenario, stage_view(rep["stages"]["aorrt"]), ens["edges"], ens["riskiest_edge"], out / "ensemble.png",
            title=f"{ens['label']} AO-RRT (seed {ens['seed']}): every edge tracked under all of M")
    if any("montecarlo" in s for r in done for s in r["stages"].values()):
        files["montecarlo"] = save_montecarlo_figure(done, list(result.labels), out / "montecarlo.png", stages)
    return files


def save_sweep_figure(scenario_name: str, result, alpha: float, out) -> dict:
    """The Pareto figure of a finished sweep (riskplan.experiments.SweepResult) as ``out`` (pareto.png)."""
    if not result.points:
        return {}
    return {"figure": save_pareto_figure(result.points, out, title=f"{scenario_name}: control cost against risk "
                                                                    f"over w_risk (alpha {alpha:g})")}
