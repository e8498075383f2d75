"""Risk you can trust (issue #33): rare-event validation, the overconfidence test and the risk budget, on plans of
maps nothing was tuned on, every plan validated on the ground-truth simulator.

Plans: the bundled maps and ``--generated`` generated ones (seeds 901.., densities 0.10-0.15), AO-RRT at
w_risk 0, 20 and 100 with ``--seeds`` seeds, and SCP on the w_risk 100 plans: both stages. Each plan gets

- plain Monte Carlo, 1000 runs (``--mc-runs``), and 5000 more when its rate is 1e-2 to 1e-1 (about 50 collisions
  or more), to check the rare-event estimate against;
- the rare-event estimate (riskplan.evaluation.montecarlo.importance_monte_carlo, ``--is-runs`` runs), and the
  same with the tracking switched off, against the independent boundary-only reference
  1 - prod_i Phi(c_i / sigma_i) (C++ ``nominalRisk``), exact for an untracked rover.

Then:

1. **Rare-event agreement with plain MC** (rates 1e-2 to 1e-1): |IS - MC| within 1.96 of their combined
   standard errors, on >= 95% of plans.
2. **Rare-event agreement with the independent reference** (>= 1e-5): within 30%, on >= 90% of plans.
3. **Runs to confirm 1e-4 to +-30%** (95%): 1.96 RSE(n) sqrt(n / N) <= 0.3, N from each plan with an estimate in
   [3e-5, 3e-4]; goal <= 20 000.
4. **Overconfidence**: per plan, the exact one-sided binomial test of "MC rate > collision_probability",
   Holm's step-down correction at the 1% family-wise level (riskplan.evaluation.reliability.overconfident);
   goal: none rejected, and
   >= 95% of plans within max(0.02, 25%) of the MC rate; every prediction >= 1e-3 within that tolerance of the
   rare-event estimate.
5. **The risk budget** (0.01) against the MC at 1000 runs: no accepted plan whose rate is above the budget
   beyond its 95% interval, no rejected plan whose rate is below it beyond its interval.

    .venv/bin/python benchmarks/bench_risk.py --out benchmarks/results_risk.json | tee benchmarks/results_risk.txt

The default run is the one that finishes on this project's 2-core machines in about half an hour: the 20 maps, one
seed, 80 plans. Issue #39's >= 300 plans: ``--seeds 4`` (320 plans, about 100 minutes here; ``--executor ray`` on
more machines).
"""

from __future__ import annotations

import argparse
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BUDGET = 0.01
WEIGHTS = (0.0, 20.0, 100.0)


def maps(generated: int) -> list:
    import riskplan
    from riskplan.scenario.generate import GeneratorOptions, generate_scenario

    out = [(name, riskplan.load_scenario(name).to_dict()) for name in sorted(riskplan.bundled_scenarios())]
    for i, d in enumerate(np.linspace(0.10, 0.15, generated)):
        out.append((f"generated-{901 + i}", generate_scenario(901 + i, GeneratorOptions(density=round(float(d), 3)))))
    return out


def one(task: dict) -> list:
    """The validated plans of one (map, w_risk, seed): AO-RRT, and SCP at w_risk 100."""
    from riskplan import _core
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.end_to_end import plan
    from riskplan.evaluation.montecarlo import importance_monte_carlo, monte_carlo
    from riskplan.scenario.loader import scenario_from_dict

    model, conformal = load_model(), load_conformal()
    sc = scenario_from_dict(task["doc"], source=task["map"])
    refiner = "scp" if task["w"] == 100.0 else "none"
    r = plan(sc, refiner, model, conformal, aorrt={"risk_weight": task["w"], "seed": task["seed"],
                                                   "max_iterations": 6000, "time_limit": 300.0},
             refine={"progress": False}, risk_budget=BUDGET)
    out = []
    for stage, s in r.stages.items():
        if not getattr(s, "has_solution", True) or stage not in ("aorrt", "scp"):
            continue
        dense = np.asarray(s.dense)
        mc = monte_carlo(sc, dense, runs=task["mc_runs"], seed=task["seed"], model=model)
        rec = {"map": task["map"], "w": task["w"], "seed": task["seed"], "stage": stage,
               "predicted": float(s.metrics["collision_probability"]), "mc_runs": mc.runs,
               "mc_collisions": mc.collisions, "mc_rate": mc.collision_rate, "mc_ci95": list(mc.ci95),
               "nominal": float(_core.nominal_risk(sc.field, dense[:, 1:3]))}
        if 0.01 <= mc.collision_rate <= 0.1:  # enough collisions to hold the rare-event estimate against
            more = monte_carlo(sc, dense, runs=5000, seed=task["seed"] + 1000, model=model)
            rec["mc_long_runs"] = mc.runs + more.runs
            rec["mc_long_collisions"] = mc.collisions + more.collisions
        imp = importance_monte_carlo(sc, dense, runs=task["is_runs"], seed=task["seed"], model=model)
        rec.update(is_estimate=imp.estimate, is_rse=imp.relative_std_error, is_upper95=imp.upper95,
                   is_runs=imp.runs)
        flat = importance_monte_carlo(sc, dense, runs=task["is_runs"], seed=task["seed"], model=model, tracking=False)
        rec.update(is_untracked=flat.estimate, is_untracked_rse=flat.relative_std_error)
        out.append(rec)
    return out


def report(recs: list, meta: dict) -> str:
    from riskplan.evaluation.reliability import overconfident, within_goal

    lines = [f"bench_risk: {len(recs)} plans on {meta['maps']} maps, commit {meta['commit']}, {meta['machine']}, "
             f"{meta['wall_s']:.0f} s", ""]
    goals = []
    # 1. IS vs plain MC on 1e-2..1e-1
    long = [r for r in recs if "mc_long_runs" in r]
    agree = []
    for r in long:
        p = r["mc_long_collisions"] / r["mc_long_runs"]
        se_mc = math.sqrt(max(p * (1 - p), 1e-12) / r["mc_long_runs"])
        se_is = r["is_rse"] * r["is_estimate"] if math.isfinite(r["is_rse"]) else float("inf")
        agree.append(abs(r["is_estimate"] - p) <= 1.96 * math.hypot(se_mc, se_is))
    frac = np.mean(agree) if agree else float("nan")
    goals.append(("rare-event estimate vs plain MC (rates 1e-2..1e-1)", ">= 95% within the CI",
                  f"{100 * frac:.0f}% of {len(agree)}", bool(agree) and frac >= 0.95))
    # 2. untracked IS vs the boundary-only reference
    ref = [r for r in recs if r["nominal"] >= 1e-5]
    close = [abs(r["is_untracked"] - r["nominal"]) <= 0.3 * r["nominal"] for r in ref]
    frac = np.mean(close) if close else float("nan")
    goals.append(("rare-event estimate vs the independent reference (>= 1e-5)", ">= 90% within 30%",
                  f"{100 * frac:.0f}% of {len(close)}", bool(close) and frac >= 0.9))
    # 3. runs to confirm 1e-4
    near = [r for r in recs if 3e-5 <= r["is_estimate"] <= 3e-4 and math.isfinite(r["is_rse"])]
    needed = [r["is_runs"] * (1.96 * r["is_rse"] / 0.3) ** 2 for r in near]
    med = float(np.median(needed)) if needed else float("nan")
    goals.append(("runs to confirm 1e-4 to +-30% (median over plans at 3e-5..3e-4)", "<= 20 000",
                  f"{med:.0f} (of {len(needed)}; max {max(needed):.0f})" if needed else "no plan in range",
                  bool(needed) and med <= 20000))
    # 4. overconfidence
    k = np.array([r["mc_collisions"] for r in recs])
    n = np.array([r["mc_runs"] for r in recs])
    pred = np.clip(np.array([r["predicted"] for r in recs]), 0.0, 1.0)
    _, rejected = overconfident(pred, k, n)
    goals.append(("overconfident plans (one-sided binomial, Holm, 1% family-wise)", f"0 of >= 300",
                  f"{int(rejected.sum())} of {len(recs)}", len(recs) >= 300 and not rejected.any()))
    within = within_goal(pred, k / n)
    goals.append(("within max(0.02, 25%) of the MC rate", ">= 95%", f"{100 * within.mean():.1f}%",
                  within.mean() >= 0.95))
    big = [r for r in recs if r["predicted"] >= 1e-3]
    conf = within_goal([r["predicted"] for r in big], [r["is_estimate"] for r in big]) if big else np.zeros(0, bool)
    goals.append(("predictions >= 1e-3 within tolerance of the rare-event estimate", "all",
                  f"{int(conf.sum())} of {len(big)}", bool(big) and conf.all()))
    # 5. the budget
    accepted_bad = [r for r in recs if r["predicted"] <= BUDGET and r["mc_ci95"][0] > BUDGET]
    rejected_bad = [r for r in recs if r["predicted"] > BUDGET and r["mc_ci95"][1] < BUDGET]
    goals.append((f"risk budget {BUDGET:g}: accepted, MC above beyond its CI", "none", str(len(accepted_bad)),
                  not accepted_bad))
    goals.append((f"risk budget {BUDGET:g}: rejected, MC below beyond its CI", "none",
                  f"{len(rejected_bad)} of {sum(r['predicted'] > BUDGET for r in recs)} rejected", not rejected_bad))
    lines += ["| measure | goal | measured | met |", "| --- | --- | --- | --- |"]
    lines += [f"| {g} | {t} | {m} | {'yes' if ok else 'NO'} |" for g, t, m, ok in goals]
    if rejected.any():
        lines += ["", "Overconfident (rejected): " + "; ".join(
            f"{r['map']} w {r['w']:g} seed {r['seed']} {r['stage']}: predicted {r['predicted']:.3g}, "
            f"MC {r['mc_collisions']}/{r['mc_runs']}" for r, bad in zip(recs, rejected) if bad)]
    if rejected_bad:
        lines += ["", "Rejected by the budget though the MC says below it (predicted, MC 95% interval): " + "; ".join(
            f"{r['map']} w {r['w']:g} s{r['seed']} {r['stage']}: {r['predicted']:.3g}, [{r['mc_ci95'][0]:.3f}, "
            f"{r['mc_ci95'][1]:.3f}]" for r in rejected_bad[:12]) + (" ..." if len(rejected_bad) > 12 else "")]
    return "\n".join(lines)


def main() -> int:
    from riskplan.experiments.executors import EXECUTORS, run_tasks
    from riskplan.files import write_json_atomic

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generated", type=int, default=17)
    ap.add_argument("--seeds", type=int, default=1, help="seeds per map and w_risk (default 1: the run that fits)")
    ap.add_argument("--mc-runs", type=int, default=1000)
    ap.add_argument("--is-runs", type=int, default=2000)
    ap.add_argument("--executor", default="process", choices=EXECUTORS)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    ms = maps(args.generated)
    tasks = [{"map": name, "doc": doc, "w": w, "seed": s, "mc_runs": args.mc_runs, "is_runs": args.is_runs}
             for name, doc in ms for w in WEIGHTS for s in range(1, args.seeds + 1)]
    t0 = time.perf_counter()
    run = run_tasks(one, tasks, executor=args.executor, workers=args.workers, desc="plans")
    recs = [r for rs in run.results if rs for r in rs]
    for i, e in sorted(run.errors.items()):
        print(f"{tasks[i]['map']} w {tasks[i]['w']} seed {tasks[i]['seed']}: {e}", file=sys.stderr)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    meta = {"maps": len(ms), "commit": commit, "machine": platform.machine(), "wall_s": time.perf_counter() - t0}
    print(report(recs, meta))
    if args.out:
        write_json_atomic(args.out, {"meta": meta, "plans": recs})
    return 1 if run.errors else 0


if __name__ == "__main__":
    sys.exit(main())
