"""AO-RRT benchmarks, side by side in one run, medians over seeds.

(a) Ensemble edge-rollout throughput: one edge (n substeps, tracked under
    all M disturbances with the Kanayama controller, CVaR of the RiskSDF
    violation) in C++ against the same rollout in JAX (jit + vmap over M, CPU).
(b) AO-RRT against OMPL's SST and RRT on the bundled scenarios, every plan
    scored by the same closed-loop CVaR edge cost (riskplan._core.score_path):
    success rate, time to first solution, and best cost at fixed budgets.

    .venv/bin/python benchmarks/bench_aorrt.py            # full: 10 seeds, budgets 0.25 1 4 s
    .venv/bin/python benchmarks/bench_aorrt.py --quick    # 3 seeds, budgets 0.25 1 s
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from timing import median_time  # noqa: E402

import riskplan
from riskplan import _core
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics import model_jax as mj
from riskplan.planning import aorrt_options, build_problem, plan_aorrt
from riskplan.planning import edge_jax as ej


def edge_throughput(repeats: int, n: int = 12):
    s = riskplan.load_scenario("paper")
    problem = build_problem(s)
    W = np.asarray(load_conformal().grid)
    ev = _core.EdgeEvaluator(problem)
    x0, u = np.array([2.5, 3.2, 0.1, 0.3, 0.0]), np.array([0.4, 0.3])
    ok, ref = ev.reference(x0, u, n)
    edge = ej.JaxEdge(mj.JaxRover.from_model(load_model()))
    from riskplan.risk import fields_jax as fj
    obs = fj.JaxObstacles.from_scenario(s)
    import jax
    import jax.numpy as jnp

    @jax.jit
    def jax_edge(x0, u, W):
        _, tracked = edge.track_ensemble(x0, u, W, n)
        viol = jax.vmap(lambda tr: jnp.sum(jnp.maximum(0.0, -jax.vmap(lambda p: fj.risk_sdf(obs, p, 0.1))(tr[1:, :2]))) * 0.05)(tracked)
        k = jnp.sort(viol)[::-1]
        return viol, k[0]  # CVaR at alpha M < 1 is the maximum

    jax_edge(x0, u, W)[0].block_until_ready()

    def timed(fn, inner):
        return median_time(fn, repeats, inner)

    t_cpp = timed(lambda: (ev.reference(x0, u, n), ev.track(ref, u)), 200)
    t_jax = timed(lambda: jax_edge(x0, u, W)[0].block_until_ready(), 50)
    print(f"(a) one edge: {n} substeps x M = {len(W)} tracked rollouts + CVaR, median of {repeats}")
    print(f"    C++ (Eigen, SoA, via pybind11)  {1 / t_cpp:9.0f} edges/s  ({t_cpp * 1e6:7.1f} us)")
    print(f"    JAX (jit + vmap over M, CPU)    {1 / t_jax:9.0f} edges/s  ({t_jax * 1e6:7.1f} us)")
    print(f"    ratio C++ / JAX                 {t_jax / t_cpp:9.1f} x")


def cost_at(trace, t):
    ok = trace[:, 0] <= t
    return float(trace[ok, 2][-1]) if ok.any() else float("nan")


def planners(scenarios, seeds, budgets):
    print(f"\n(b) planners, {len(seeds)} seeds, budgets {budgets} s; cost = closed-loop CVaR edge cost "
          f"(effort + time + w_risk CVaR), medians over solved runs")
    head = f"{'scenario':10s} {'planner':7s} {'success':>8s} {'t_first (s)':>11s} " + " ".join(
        f"{'cost@' + format(b, 'g') + 's':>10s}" for b in budgets)
    print(head)
    print("-" * len(head))
    for name in scenarios:
        s = riskplan.load_scenario(name)
        problem, opts = build_problem(s), aorrt_options()
        rows = {"aorrt": [], "sst": [], "rrt": []}
        for seed in seeds:
            p = plan_aorrt(s, time_limit=max(budgets), seed=seed)
            rows["aorrt"].append((p.timings["first_solution_s"], [cost_at(p.trace, b) if p.has_solution else np.nan
                                                                  for b in budgets]))
            sst_costs, first = [], None
            for b in budgets:
                r = _core.run_ompl_planner(problem, opts, "sst", b, seed)
                if r.solved:
                    sc = _core.score_path(problem, opts, r.controls, r.substeps)
                    sst_costs.append(sc.cost if sc.valid and sc.reaches_goal else np.nan)
                    first = b if first is None else first
                else:
                    sst_costs.append(np.nan)
            rows["sst"].append((first, sst_costs))  # SST only reports at the end: first budget that solved
            r = _core.run_ompl_planner(problem, opts, "rrt", max(budgets), seed)
            c = _core.score_path(problem, opts, r.controls, r.substeps).cost if r.solved else np.nan
            rows["rrt"].append((r.time_s if r.solved else None, [c if r.solved and r.time_s <= b else np.nan
                                                                 for b in budgets]))
        for planner, runs in rows.items():
            firsts = [f for f, _ in runs if f is not None]
            succ = np.mean([any(np.isfinite(c)) for _, c in runs])
            costs = np.array([c for _, c in runs], dtype=float)
            med = [np.nanmedian(costs[:, j]) if np.isfinite(costs[:, j]).any() else np.nan for j in range(len(budgets))]
            tf = f"{statistics.median(firsts):11.3f}" if firsts else f"{'-':>11s}"
            tag = "<=" if planner == "sst" else "  "
            print(f"{name:10s} {planner:7s} {succ:8.0%} {tag}{tf[2:] if tag.strip() else tf} " +
                  " ".join(f"{m:10.3f}" for m in med))
    print("SST hands over its path only when solve() returns, so its t_first is the smallest budget that solved.")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    n_seeds = args.seeds or (3 if args.quick else 10)
    budgets = [0.25, 1.0] if args.quick else [0.25, 1.0, 4.0]
    edge_throughput(args.repeats)
    planners(sorted(riskplan.bundled_scenarios()), list(range(1, n_seeds + 1)), budgets)


if __name__ == "__main__":
    main()
