"""SCP benchmark: riskplan's refinement loop against peers on the same starts,
side by side in one run.

Cases: the paper scenario from a risk-neutral and from a risk-aware AO-RRT
start, the corridor and the boulders (risk-aware starts), each for several
seeds (AO-RRT budgeted by iterations, so the starts do not depend on the
machine). For each case, after JAX compilation:

- riskplan with the paper's step (``step.curvature = "none"``: the
  subproblem of eqs. 7-8 as written): JAX linearisation (one compiled call
  per iteration) + direct Clarabel assembly; median of ``--repeats`` runs.
  Time split into Jacobians + risk gradients, assembly, solve.
- the same loop with Clarabel's default tolerance 1e-8 (the previous
  default): how much the chosen tolerance moves the final J.
- the default step (``step.curvature = "bfgs"`` since issue #31: exact
  Hessian blocks at the start, then damped block BFGS): median of
  ``--repeats`` runs, iterations, Jacobian time, final J.
- a warm refinement after a replan (``refine_scp(warm=, advance=)``): the
  default step's result advanced 1 m, 1-3 rocks dropped near the rest of the
  route (riskplan.scenario.generate.obstacles_near_route, the AO-RRT
  replanning benchmark's trial), AO-RRT replanned on its kept tree (2000
  iterations), then refined warm and cold.
- the same loop with the subproblem built in CVXPY with Parameters (DPP).
- Ipopt on the nonlinear problem with the exact Hessian of the Lagrangian
  (JAX), run to its own convergence; its status is printed.

Also, in fresh processes: a first refinement with an empty persistent cache,
again with that cache (and the exported programs, riskplan.refine.aot)
filled, and on another map of that size; and the wall time of the README
demo's ``riskplan plan paper`` in a second process.

The per-iteration convergence curves (J and max defect of every iteration of
riskplan's loop, every case) go to ``--curves`` (CSV).

    .venv/bin/python benchmarks/bench_scp.py [--seeds 5] [--repeats 3] [--no-ipopt] \
        [--curves benchmarks/results_scp_convergence.csv] | tee benchmarks/results_scp.txt
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import riskplan
from riskplan.planning import plan_aorrt
from riskplan.refine import RefineOptions, refine_scp

CASES = (("paper", 0.0), ("paper", 5.0), ("corridor", 5.0), ("boulders", 5.0))
AORRT_ITERATIONS = 6000
def options(**nested) -> RefineOptions:
    """RefineOptions without a progress bar, with nested overrides."""
    return RefineOptions.from_overrides({"progress": False, **nested})


START_ALPHA = 0.1  # AO-RRT alpha of the starts: its default before w_risk 100 / alpha 0.01, kept so the cases stay the same

_FRESH = """
import sys, time, numpy as np, riskplan
from riskplan.planning import plan_aorrt
from riskplan.refine import RefineOptions, refine_scp
s = riskplan.load_scenario("paper")
p = plan_aorrt(s, max_iterations=%d, time_limit=300.0, risk_weight=0.0, seed=1)
if sys.argv[1] == "moved":  # another map of the same size: every obstacle moved by 0.1 m, sigmas changed
    d = s.to_dict()
    for i, o in enumerate(d["obstacles"]):
        o["sigma"] *= 1.0 + 0.1 * i
        if "circle" in o:
            o["circle"]["center"] = [c + 0.1 for c in o["circle"]["center"]]
        else:
            o["polygon"] = [[x + 0.1, y - 0.1] for x, y in o["polygon"]]
    s = riskplan.scenario_from_dict(d)
o = RefineOptions.from_overrides({"progress": False, "stop": {"max_iterations": 1}})
times = []
for _ in range(2):  # the first refinement in this process, then the steady state
    t = time.perf_counter()
    refine_scp(s, p.states, p.controls, p.substeps, options=o)
    times.append(time.perf_counter() - t)
print(times[0], times[1])
""" % AORRT_ITERATIONS


def fresh_process_compile() -> tuple[float, float, float, float]:
    """Seconds of a first one-iteration refinement in a new process (JAX tracing, compilation or cache load,
    the iteration): with an empty persistent cache, with it filled by the same map, and on another map of the
    same size (obstacles moved) with the cache filled by the first; and the steady-state time of the same
    refinement (its second run in the process)."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "JAX_COMPILATION_CACHE_DIR": cache, "RISKPLAN_JAX_CACHE": "1"}
        runs = [[float(v) for v in subprocess.run([sys.executable, "-c", _FRESH, which], env=env, check=True,
                                                  capture_output=True, text=True).stdout.split()[-2:]]
                for which in ("paper", "paper", "moved")]
    return runs[0][0], runs[1][0], runs[2][0], runs[1][1]


def warm_case(scenario, start, refined, seed: int) -> dict:
    """The warm refinement after a replan (module docstring) against a cold one on the same map: times (s),
    iterations, J difference (%), and how the warm refinement started."""
    from riskplan.planning import aorrt_options
    from riskplan.planning.replan import Replanner
    from riskplan.scenario import scenario_from_dict
    from riskplan.scenario.generate import obstacles_near_route

    d = np.asarray(refined.dense)
    along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(d[:, 1:3], axis=0).T))]
    i = int(np.searchsorted(along, 1.0))
    if i >= len(d) - 10:
        return {}
    t, x = float(d[i, 0]), d[i, 1:]
    rng = np.random.default_rng(seed)
    doc = obstacles_near_route(scenario, d[i:, 1:3], int(rng.integers(1, 4)), seed=seed)
    doc["start"] = x.tolist()
    try:
        moved = scenario_from_dict(doc, source="warm case")
    except riskplan.ScenarioError:
        return {}
    tree = Replanner(scenario, aorrt_options(max_iterations=AORRT_ITERATIONS, time_limit=300.0, seed=seed,
                                             alpha=START_ALPHA))
    tree.plan()
    tree.advance(x, t)
    tree.update(moved)
    replanned = tree.plan(2000)
    if not replanned.has_solution:
        return {}
    args = (moved, replanned.states, replanned.controls, replanned.substeps)
    o = options()
    once = options(stop={"max_iterations": 1})
    refine_scp(*args, options=once)  # compile this size, and the warm start's (its own knots)
    refine_scp(*args, options=once, warm=refined, advance=t)
    t0 = time.perf_counter()
    cold = refine_scp(*args, options=o)
    cold_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm = refine_scp(*args, options=o, warm=refined, advance=t)
    warm_s = time.perf_counter() - t0
    return {"warm_s": warm_s, "cold_s": cold_s, "warm_its": len(warm.log), "warm_how": warm.metrics["warm_start"],
            "warm_vs_cold": 100 * (warm.cost - cold.cost) / abs(cold.cost)}


def demo_second_process() -> float:
    """Wall seconds of the README demo's ``riskplan plan paper`` in a second process (the first fills the caches)."""
    exe = Path(sys.executable).parent / "riskplan"
    with tempfile.TemporaryDirectory() as out:
        walls = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run([str(exe), "plan", "paper", "--out", out, "--no-progress"], check=True,
                           capture_output=True)
            walls.append(time.perf_counter() - t0)
    return walls[-1]


def per_iteration(r, key):
    return r.timings.get(key, float("nan")) / max(1, len(r.log))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-ipopt", action="store_true")
    ap.add_argument("--no-cvxpy", action="store_true")
    ap.add_argument("--curves", type=Path, default=Path(__file__).parent / "results_scp_convergence.csv")
    args = ap.parse_args()
    if not args.no_cvxpy:
        from riskplan.refine import cvxpy_oracle as cvx

    cold, warm, moved, steady = fresh_process_compile()
    print(f"fresh process, first refinement (paper, 1 iteration, default step): {cold:.1f} s with an empty JAX cache, "
          f"{warm:.2f} s with the persistent cache and the exported programs filled, {moved:.2f} s on another map of "
          f"that size (obstacles moved); steady state {steady:.2f} s: {warm - steady:+.2f} s above it")
    print(f"the README demo's riskplan plan paper, second process: {demo_second_process():.1f} s wall")
    print(f"starts: AO-RRT, {AORRT_ITERATIONS} iterations, seeds 1-{args.seeds}; riskplan times are medians of "
          f"{args.repeats} runs; M = 9\n")
    head = (f"{'case':16s} {'K':>3s} {'total s':>7s} {'iters':>5s} {'jac ms':>6s} {'asm+solve':>9s} {'J':>9s} "
            f"{'defect':>7s} {'status':10s} | {'J tol1e-8':>9s} | {'CVXPY s':>7s} {'speed-up':>8s} | "
            f"{'Ipopt s':>7s} {'its':>4s} {'J Ipopt':>9s} {'SCP vs Ipopt':>12s} {'Ipopt status':22s} | "
            f"{'bfgs s':>6s} {'its':>3s} {'J bfgs':>9s} {'vs SCP':>7s} {'vs Ipopt':>8s} {'bfgs status':14s} | "
            f"{'warm s':>6s} {'its':>3s} {'vs cold':>7s} warm start")
    print(head)
    rows, curves = [], []
    for name, risk_weight in CASES:
        scenario = riskplan.load_scenario(name)
        for seed in range(1, args.seeds + 1):
            start = plan_aorrt(scenario, max_iterations=AORRT_ITERATIONS, time_limit=300.0, risk_weight=risk_weight,
                               alpha=START_ALPHA, seed=seed)  # the iteration budget decides, not the 1 s default
            if not start.has_solution:
                print(f"{name}/w{risk_weight:g}/s{seed}: AO-RRT found no solution, skipped")
                continue
            x, u, n = start.states, start.controls, start.substeps
            opts = options(step={"curvature": "none"})  # the paper's step
            refine_scp(scenario, x, u, n, options=options(stop={"max_iterations": 1}, step={"curvature": "none"}))
            ours = [refine_scp(scenario, x, u, n, options=opts) for _ in range(args.repeats)]
            r = ours[0]
            case = f"{name}/w{risk_weight:g}/s{seed}"
            for e in r.log:
                curves.append({"case": case + "/paper", "iteration": e.iteration, "J": e.cost, "max_defect": e.max_defect,
                               "trust": e.trust, "accepted": int(e.accepted), "rho": e.rho})
            row = {
                "case": case, "K": len(u),
                "total": statistics.median(o.timings["total_s"] for o in ours), "iters": len(r.log),
                "jac": statistics.median(per_iteration(o, "jacobian_s") for o in ours) * 1e3,
                "asm_solve": statistics.median(per_iteration(o, "assembly_s") + per_iteration(o, "solve_s")
                                               + per_iteration(o, "setup_s") for o in ours) * 1e3,
                "J": r.cost, "defect": r.max_defect, "status": r.status,
            }
            refine_scp(scenario, x, u, n, options=options(stop={"max_iterations": 2}, step={"curvature": "bfgs"}))
            curved = [refine_scp(scenario, x, u, n, options=options(step={"curvature": "bfgs"}))
                      for _ in range(args.repeats)]
            row.update(curv_total=statistics.median(o.timings["total_s"] for o in curved),
                       curv_iters=len(curved[0].log), J_curv=curved[0].cost, curv_status=curved[0].status,
                       curv_vs_scp=100 * (curved[0].cost - r.cost) / abs(r.cost),
                       curv_jac=statistics.median(per_iteration(o, "jacobian_s") for o in curved) * 1e3,
                       curv_asm_solve=statistics.median(per_iteration(o, "assembly_s") + per_iteration(o, "solve_s")
                                                        + per_iteration(o, "setup_s") for o in curved) * 1e3)
            for e in curved[0].log:
                curves.append({"case": case + "/default", "iteration": e.iteration, "J": e.cost,
                               "max_defect": e.max_defect, "trust": e.trust, "accepted": int(e.accepted),
                               "rho": e.rho})
            row.update(warm_case(scenario, start, curved[0], seed))
            row["J_tight"] = refine_scp(scenario, x, u, n, options=options(solver={"tolerance": 1e-8},
                                                                           step={"curvature": "none"})).cost
            if not args.no_cvxpy:
                c = refine_scp(scenario, x, u, n, options=opts, subproblem=cvx.parametrised())
                row["cvxpy"] = c.timings["total_s"]
                row["speedup"] = c.timings["total_s"] / row["total"]
            if not args.no_ipopt:
                from riskplan.refine.ipopt_ref import refine_ipopt
                ip = refine_ipopt(scenario, x, u, n, options=opts)
                row.update(ipopt=ip.timings["total_s"], ipopt_its=ip.timings["ipopt_iterations"], J_ipopt=ip.cost,
                           ipopt_status=ip.timings["ipopt_status"],
                           gap=100 * (row["J"] - ip.cost) / abs(ip.cost),
                           curv_gap=100 * (row["J_curv"] - ip.cost) / abs(ip.cost))
            rows.append(row)
            nan = float("nan")
            print(f"{case:16s} {row['K']:3d} {row['total']:7.2f} {row['iters']:5d} {row['jac']:6.1f} "
                  f"{row['asm_solve']:9.1f} {row['J']:9.4f} {row['defect']:7.1e} {row['status']:10.10s} | "
                  f"{row['J_tight']:9.4f} | {row.get('cvxpy', nan):7.2f} {row.get('speedup', nan):7.2f}x | "
                  f"{row.get('ipopt', nan):7.2f} {row.get('ipopt_its', 0):4d} {row.get('J_ipopt', nan):9.4f} "
                  f"{row.get('gap', nan):+11.2f}% {row.get('ipopt_status', ''):22.22s} | "
                  f"{row['curv_total']:6.2f} {row['curv_iters']:3d} {row['J_curv']:9.4f} {row['curv_vs_scp']:+6.2f}% "
                  f"{row.get('curv_gap', nan):+7.2f}% {row['curv_status']:14.14s} | "
                  f"{row.get('warm_s', nan):6.2f} {row.get('warm_its', 0):3d} {row.get('warm_vs_cold', nan):+7.2f}% "
                  f"{row.get('warm_how', '-')[:24]}", flush=True)

    def med(key):
        vals = [r[key] for r in rows if key in r and np.isfinite(r[key])]
        return statistics.median(vals) if vals else float("nan")

    tight_gap = [100 * (r["J"] - r["J_tight"]) / abs(r["J_tight"]) for r in rows]
    print(f"\nmedians over {len(rows)} cases: SCP total {med('total'):.2f} s, {med('iters'):.0f} iterations, "
          f"Jacobians + risk gradients {med('jac'):.1f} ms/it, assembly + solve {med('asm_solve'):.1f} ms/it")
    print(f"final J against Clarabel tolerance 1e-8: median {statistics.median(tight_gap):+.3f}%, "
          f"worst {max(tight_gap):+.3f}%")
    if not args.no_cvxpy:
        print(f"speed-up over the CVXPY-Parameters loop: median {med('speedup'):.2f}x")
    if not args.no_ipopt:
        print(f"Ipopt (exact Hessian): median {med('ipopt'):.2f} s; SCP final J vs Ipopt: median {med('gap'):+.2f}%, "
              f"worst {max(r['gap'] for r in rows):+.2f}%; SCP faster in "
              f"{sum(r['total'] < r['ipopt'] for r in rows)}/{len(rows)} cases")
    curv_speedup = [r["total"] / r["curv_total"] for r in rows]
    print(f"the default step, curvature='bfgs': median {med('curv_total'):.2f} s, {med('curv_iters'):.0f} iterations, "
          f"{statistics.median(curv_speedup):.2f}x faster than the paper's step (faster in "
          f"{sum(v > 1 for v in curv_speedup)}/{len(rows)}); final J against it: median {med('curv_vs_scp'):+.2f}%, "
          f"worst {max(r['curv_vs_scp'] for r in rows):+.2f}%"
          + (f"; against Ipopt: median {med('curv_gap'):+.2f}%, worst {max(r['curv_gap'] for r in rows):+.2f}%"
             if not args.no_ipopt else ""))
    print(f"curvature='bfgs' status: "
          f"{ {s: sum(r['curv_status'] == s for r in rows) for s in sorted({r['curv_status'] for r in rows})} }")
    print(f"default step ('bfgs'): Jacobians + risk gradients {med('curv_jac'):.1f} ms/it, assembly + solve "
          f"{med('curv_asm_solve'):.1f} ms/it")
    warm = [r for r in rows if "warm_s" in r]
    used = [r for r in warm if r["warm_how"] == "warm"]
    if warm:
        print(f"warm refinement after a replan (advance 1 m, 1-3 rocks): warm start used on {len(used)}/{len(warm)}; "
              f"median {statistics.median(r['warm_s'] for r in used) if used else float('nan'):.2f} s, "
              f"{statistics.median(r['warm_its'] for r in used) if used else float('nan'):.0f} iterations, J against "
              f"a cold refinement on the same map: median "
              f"{statistics.median(r['warm_vs_cold'] for r in used) if used else float('nan'):+.2f}%, worst "
              f"{max((r['warm_vs_cold'] for r in used), default=float('nan')):+.2f}%; cold refinement median "
              f"{statistics.median(r['cold_s'] for r in warm):.2f} s")
    by_status = {}
    for r in rows:
        by_status[r["status"]] = by_status.get(r["status"], 0) + 1
    print(f"SCP status (the paper's step): {by_status}")
    args.curves.parent.mkdir(parents=True, exist_ok=True)
    with open(args.curves, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(curves[0]))
        w.writeheader()
        w.writerows(curves)
    print(f"convergence curves: {args.curves}")


if __name__ == "__main__":
    main()
