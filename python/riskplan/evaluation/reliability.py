"""Does a plan's predicted risk say how often it collides? Predicted against
Monte Carlo collision rates over every validated plan of experiment and sweep
results: for the paper's R_traj and for ``collision_probability``.

    points = reliability_points(["out/experiment/results.json", "out/sweep_aorrt/sweep.json"])
    summary = reliability_summary(points)

Per predictor: Spearman's rank correlation with the Monte Carlo rate; the
fraction of plans whose prediction is within max(0.02, 25%) of it (issue #15's
goal: >= 90%); the plans predicted at <= 0.01 that collide in more than 3% of
runs (goal: none); and a binned reliability table (mean predicted against
mean observed per bin of the prediction).

**The overconfidence test** (:func:`overconfident`): "within tolerance" cannot
tell a small systematic overconfidence from noise. Per plan, the exact
one-sided binomial test of H0 "the true rate <= the prediction" against the
Monte Carlo's k collisions in n runs, p = P(X >= k | n, prediction), and
Holm's step-down correction over all plans at the 1% family-wise level
(:func:`holm`): a plan is rejected, overconfident, only when the Monte Carlo
says its prediction is too low beyond what chance over that many plans
explains.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.files import read_json

PREDICTORS = (("joint_collision_risk", "R_traj"), ("collision_probability", "collision_probability"))
BIN_EDGES = (0.0, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0)  # of the prediction; the last bin includes 1
ABS_TOLERANCE, REL_TOLERANCE = 0.02, 0.25
SAFE_PREDICTION, SAFE_RATE = 0.01, 0.03


@dataclass(frozen=True)
class ReliabilityPoint:
    source: str          # the results file
    plan: str            # e.g. "risk-aware seed 3" or "w_risk 20 seed 2"
    stage: str           # "aorrt", "scp", ...
    joint_collision_risk: float
    collision_probability: float
    mc_collision_rate: float
    mc_runs: int


def _case_points(doc: dict, source: str) -> list:
    out = []
    for case in doc.get("cases", []):
        for stage, rec in case.get("stages", {}).items():
            m, mc = rec.get("metrics") or {}, rec.get("montecarlo")
            if mc and "collision_probability" in m:
                out.append(ReliabilityPoint(source, f"{case['label']} seed {case['seed']}", stage,
                                            float(m["joint_collision_risk"]), float(m["collision_probability"]),
                                            float(mc["collision_rate"]), int(mc["runs"])))
    return out


def _sweep_points(doc: dict, source: str) -> list:
    runs = int(doc.get("config", {}).get("mc_runs", 0))
    out = []
    for p in doc.get("points", []):
        if p.get("mc_collision_rate") is not None and p.get("collision_probability") is not None:
            out.append(ReliabilityPoint(source, f"w_risk {p['risk_weight']:g} seed {p['seed']}", p["stage"],
                                        float(p["joint_collision_risk"]), float(p["collision_probability"]),
                                        float(p["mc_collision_rate"]), runs))
    return out


def reliability_points(paths) -> list:
    """Every validated plan with both predictions in experiment (riskplan.experiment/1) and sweep
    (riskplan.sweep/1) result files; a file without any is an error naming it."""
    points = []
    for path in paths:
        doc = read_json(Path(path), "results file")
        fmt = doc.get("format") if isinstance(doc, dict) else None
        if fmt == "riskplan.experiment/1":
            found = _case_points(doc, str(path))
        elif fmt == "riskplan.sweep/1":
            found = _sweep_points(doc, str(path))
        else:
            raise RiskplanError(f"{path}: format: expected riskplan.experiment/1 or riskplan.sweep/1, got {fmt!r}")
        if not found:
            raise RiskplanError(f"{path}: no plan has both a Monte Carlo rate and a collision_probability (results "
                                f"written before collision_probability existed, or run with --mc-runs 0)")
        points.extend(found)
    return points


def within_goal(predicted, observed) -> np.ndarray:
    """|predicted - observed| <= max(0.02, 25% of observed), elementwise."""
    predicted, observed = np.asarray(predicted, float), np.asarray(observed, float)
    return np.abs(predicted - observed) <= np.maximum(ABS_TOLERANCE, REL_TOLERANCE * observed)


def _bins(predicted: np.ndarray, observed: np.ndarray) -> list:
    rows = []
    for lo, hi in zip(BIN_EDGES[:-1], BIN_EDGES[1:]):
        sel = (predicted >= lo) & ((predicted < hi) | (hi == BIN_EDGES[-1]))
        if sel.any():
            rows.append({"bin": [lo, hi], "plans": int(sel.sum()), "mean_predicted": float(predicted[sel].mean()),
                         "mean_observed": float(observed[sel].mean())})
    return rows


FAMILY_WISE = 0.01


def holm(p_values, alpha: float = FAMILY_WISE) -> np.ndarray:
    """Holm's step-down correction: which hypotheses are rejected at family-wise level ``alpha`` (bool (m,), in the
    order given)."""
    p = np.asarray(p_values, dtype=float)
    reject = np.zeros(len(p), dtype=bool)
    for rank, i in enumerate(np.argsort(p)):
        if p[i] > alpha / (len(p) - rank):
            break
        reject[i] = True
    return reject


def overconfident(predicted, collisions, runs, alpha: float = FAMILY_WISE) -> tuple:
    """(p-values (m,), rejected (m,) bool): the one-sided exact binomial test of "the MC rate exceeds the
    prediction" per plan (P(X >= k | n, predicted)), Holm-corrected at ``alpha`` (module docstring)."""
    from scipy.stats import binom

    k, n = np.asarray(collisions, dtype=int), np.asarray(runs, dtype=int)
    q = np.clip(np.asarray(predicted, dtype=float), 0.0, 1.0)
    p = np.where(k > 0, binom.sf(k - 1, n, q), 1.0)
    return p, holm(p, alpha)


def reliability_summary(points: list) -> dict:
    """Per predictor: spearman, within_goal (fraction), unsafe_low (plans predicted <= 0.01 that collide > 3%),
    bins; plus the number of plans."""
    from scipy.stats import spearmanr

    if len(points) < 3:
        raise RiskplanError(f"reliability: need at least 3 validated plans, got {len(points)}")
    observed = np.array([p.mc_collision_rate for p in points])
    out = {"plans": len(points), "predictors": {}}
    for key, label in PREDICTORS:
        predicted = np.array([getattr(p, key) for p in points])
        rho = spearmanr(predicted, observed)[0]
        unsafe = [f"{p.source}: {p.plan} ({p.stage})" for p, q, o in zip(points, predicted, observed)
                  if q <= SAFE_PREDICTION and o > SAFE_RATE]
        collisions = np.rint(observed * np.array([p.mc_runs for p in points])).astype(int)
        _, rejected = overconfident(predicted, collisions, [p.mc_runs for p in points])
        out["predictors"][label] = {
            "spearman": float(rho) if np.isfinite(rho) else None,
            "overconfident": [f"{p.source}: {p.plan} ({p.stage})" for p, bad in zip(points, rejected) if bad],
            "within_goal": float(within_goal(predicted, observed).mean()),
            "unsafe_low": unsafe,
            "mean_error": float(np.mean(predicted - observed)),
            "bins": _bins(predicted, observed),
        }
    return out


def reliability_markdown(summary: dict, sources: list) -> str:
    lines = [f"# Predicted risk against Monte Carlo collisions ({summary['plans']} plans)", "",
             "Sources: " + ", ".join(f"`{s}`" for s in sources), "",
             "| predictor | Spearman rank correlation | within max(0.02, 25%) of the MC rate | "
             "predicted <= 0.01 but collides > 3% | overconfident (binomial, Holm, 1% family-wise) | "
             "mean (predicted - MC) |", "|---|---|---|---|---|---|"]
    for label, s in summary["predictors"].items():
        rho = "n/a" if s["spearman"] is None else f"{s['spearman']:.3f}"
        lines.append(f"| {label} | {rho} | {100 * s['within_goal']:.0f}% | {len(s['unsafe_low'])} | "
                     f"{len(s['overconfident'])} | {s['mean_error']:+.3f} |")
    for label, s in summary["predictors"].items():
        lines += ["", f"## {label}: mean per bin of the prediction", "",
                  "| bin | plans | mean predicted | mean MC rate |", "|---|---|---|---|"]
        lines += [f"| [{b['bin'][0]:g}, {b['bin'][1]:g}) | {b['plans']} | {b['mean_predicted']:.4f} | "
                  f"{b['mean_observed']:.4f} |" for b in s["bins"]]
        if s["unsafe_low"]:
            lines += ["", "Predicted <= 0.01 but colliding in more than 3% of runs: " + "; ".join(s["unsafe_low"])]
        if s["overconfident"]:
            lines += ["", "Overconfident (rejected by the binomial test): " + "; ".join(s["overconfident"])]
    return "\n".join(lines) + "\n"
