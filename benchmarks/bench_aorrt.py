"""AO-RRT benchmarks, side by side in one run, medians over repeats and seeds.

(a) One ensemble edge (12 substeps, nominal reference + tracked under all M
    disturbances with the Kanayama controller + CVaR of the RiskSDF
    violation): C++ through pybind11 against the JAX twin (jit + vmap over M,
    CPU), and the C++ micro-benchmark (benchmarks/cpp/bench_edge.cpp) of the
    portable build and of the host-tuned build (RISKPLAN_NATIVE), if built.
(b) The demo's AO-RRT stage (paper, w_risk 50, alpha 0.01, 12 000
    iterations, seed 1), median wall time.
(c) Nearest-neighbour scaling: iterations per second at 10^3, 10^4 and 10^5
    nodes, from the tree's growth record, on a walled-off goal with goal_bias
    0 (no solution, so no pruning and no bound rejection: every iteration is
    the same work), risk-neutral and with the default risk weight.
(d) AO-RRT against OMPL's SST and RRT on every bundled scenario, each plan
    scored by the same closed-loop CVaR edge cost (riskplan._core.score_path):
    success rate, time to first solution, cost at fixed budgets. OMPL's
    random seed is process-global (ompl::RNG::setSeed acts once per
    process), so every (scenario, seed) runs in a process of its own, and a
    seed in the table is a seed.

    With --ompl-log OUT.log, table (d)'s runs are also written in OMPL's
    benchmark log format (riskplan.evaluation.ompl_log), one experiment per
    scenario in OUT_<scenario>.log, and as the SQLite database OMPL's
    ompl_benchmark_statistics.py makes of them (OUT.db, Planner Arena loads
    it). Each run's final path carries OMPL's properties (time, solved,
    status, solution length, ...) and riskplan's: closed-loop cost and CVaR
    under M, R_traj, and the Monte Carlo collision rate on the ground-truth
    simulator (--mc-runs runs, seed = the planner seed); AO-RRT's anytime
    progress ("best cost REAL") comes from its trace, SST's from its
    per-budget runs.

    .venv/bin/python benchmarks/bench_aorrt.py            # full: 10 seeds, budgets 0.25 1 4 s
    .venv/bin/python benchmarks/bench_aorrt.py --quick    # 3 seeds, budgets 0.25 1 s, smaller trees
    .venv/bin/python benchmarks/bench_aorrt.py --tables d --quick --ompl-log out/aorrt.log
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import re
import statistics
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from timing import median_time  # noqa: E402

import riskplan  # noqa: E402
from riskplan import _core  # noqa: E402
from riskplan.planning import aorrt_options, build_problem, plan_aorrt  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# A goal walled off in a 0.4 m strip at the right edge: no solution, so no pruning and no bound rejection, and
# with goal_bias 0 the samples fall where the tree can grow (93% of the workspace): every iteration is the same
# work whatever the tree's size, and the rate measures the nearest-neighbour search.
WALLED = {
    "name": "walled", "workspace": [6.0, 4.0], "robot": {"radius": 0.2},
    "start": [0.5, 2.0, 0.0, 0.0, 0.0], "goal": [5.7, 2.0, 0.0, 0.0, 0.0], "goal_tolerance": {"position": 0.1},
    "obstacles": [{"polygon": [[5.3, 0.0], [5.4, 0.0], [5.4, 4.0], [5.3, 4.0]], "sigma": 0.05},
                  {"circle": {"center": [2.5, 2.0], "radius": 0.4}, "sigma": 0.1}],
}


def edge_throughput(repeats: int, n: int = 12):
    import jax
    import jax.numpy as jnp

    from riskplan.dynamics import load_conformal, load_model
    from riskplan.dynamics import model_jax as mj
    from riskplan.planning import edge_jax as ej
    from riskplan.risk import fields_jax as fj

    s = riskplan.load_scenario("paper")
    problem = build_problem(s)
    W = np.asarray(load_conformal().grid)
    ev = _core.EdgeEvaluator(problem)
    x0, u = np.array([2.5, 3.2, 0.1, 0.3, 0.0]), np.array([0.4, 0.3])
    ok, ref = ev.reference(x0, u, n)
    edge = ej.JaxEdge(mj.JaxRover.from_model(load_model()))
    obs = fj.JaxObstacles.from_scenario(s)

    @jax.jit
    def jax_edge(x0, u, W):
        _, tracked = edge.track_ensemble(x0, u, W, n)
        viol = jax.vmap(lambda tr: jnp.sum(jnp.maximum(0.0, -jax.vmap(lambda p: fj.risk_sdf(obs, p, 0.1))(tr[1:, :2]))) * 0.05)(tracked)
        k = jnp.sort(viol)[::-1]
        return viol, k[0]  # CVaR at alpha M < 1 is the maximum

    jax_edge(x0, u, W)[0].block_until_ready()
    t_cpp = median_time(lambda: (ev.reference(x0, u, n), ev.track(ref, u)), repeats, 500)
    t_jax = median_time(lambda: jax_edge(x0, u, W)[0].block_until_ready(), repeats, 50)
    print(f"(a) one edge: {n} substeps x M = {len(W)} tracked rollouts + CVaR, median of {repeats}")
    print(f"    C++ (via pybind11: reference + track)  {1 / t_cpp:9.0f} edges/s  ({t_cpp * 1e6:7.1f} us)")
    print(f"    JAX twin (jit + vmap over M, CPU)      {1 / t_jax:9.0f} edges/s  ({t_jax * 1e6:7.1f} us)")
    print(f"    ratio C++ / JAX                        {t_jax / t_cpp:9.1f} x")
    for label, build in (("portable build (default)", "cpp"), ("host-tuned build (RISKPLAN_NATIVE)", "cpp-native")):
        exe = ROOT / "build" / build / "bench_edge"
        if not exe.exists():
            print(f"    {label}: {exe} not built")
            continue
        runs = [subprocess.run([str(exe), str(ROOT / "python/riskplan/models/default_model.json")],
                               capture_output=True, text=True, check=True).stdout for _ in range(3)]
        table = {}
        for out in runs:
            for line in out.splitlines():
                m = re.match(r"^(.*?)\s+([\d.]+) ns$", line)
                if m:
                    table.setdefault(m.group(1), []).append(float(m.group(2)))
        print(f"    C++ micro-benchmark, {label}, median of 3 runs (each a median of 7):")
        for name, values in table.items():
            print(f"      {name:24s} {statistics.median(values):9.0f} ns")
        kernel = [line for line in runs[0].splitlines() if line.startswith("network kernel")]
        if kernel:
            print(f"      {kernel[0]}")


def demo_stage(repeats: int):
    s = riskplan.load_scenario("paper")
    times, cost = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        p = plan_aorrt(s, risk_weight=50.0, alpha=0.01, max_iterations=12000, time_limit=600.0, seed=1)
        times.append(time.perf_counter() - t0)
        cost = p.cost
    print(f"\n(b) demo AO-RRT stage (paper, w_risk 50, alpha 0.01, 12 000 iterations, seed 1): "
          f"{statistics.median(times):.3f} s median of {repeats} ({12000 / statistics.median(times):.0f} it/s), "
          f"cost {cost:.4f}, {p.stats['nodes']} nodes")


def rate_at(growth: np.ndarray, nodes: int, window: int) -> float:
    """Iterations per second while the tree grew from `nodes` to `nodes + window`."""
    rows = {int(r[0]): r for r in growth}
    a, b = rows.get(nodes), rows.get(nodes + window)
    if a is None or b is None:
        return float("nan")
    return (b[1] - a[1]) / (b[2] - a[2])


def nn_scaling(sizes):
    print(f"\n(c) iterations/s against tree size (nodes {', '.join(format(n, ',') for n in sizes)}), "
          "from the growth record (window: the next 1000 nodes; 10,000 at 10^5)")
    s = riskplan.scenario_from_dict(WALLED)
    top = max(sizes)
    window = {n: (10000 if n >= 100000 else 1000) for n in sizes}
    for label, kw in (("walled-off goal, goal_bias 0, risk-neutral", {"risk_weight": 0.0}),
                      (f"walled-off goal, goal_bias 0, default w_risk {aorrt_options().risk_weight:g} "
                       "(ensemble every edge)", {})):
        t0 = time.perf_counter()
        p = plan_aorrt(s, time_limit=3600.0, max_nodes=top + window[top] + 1, seed=1, goal_bias=0.0, **kw)
        g = np.asarray(p.growth)
        rates = {n: rate_at(g, n, window[n]) for n in sizes}
        base = rates[min(sizes)]
        print(f"    {label}: " + ", ".join(f"{n:,}: {r:,.0f} it/s" for n, r in rates.items()) +
              f"; ratio {max(sizes):,} / {min(sizes):,}: {rates[top] / base:.2f}"
              f"  (nearest-neighbour share {p.timings['nearest_s'] / p.timings['total_s']:.0%}, "
              f"{time.perf_counter() - t0:.0f} s)")


def cost_at(trace, t):
    trace = np.asarray(trace)
    if trace.size == 0:
        return float("nan")
    ok = trace[:, 0] <= t
    return float(trace[ok, 2][-1]) if ok.any() else float("nan")


def path_properties(s, problem, opts, controls, substeps, mc_runs: int, seed: int) -> dict:
    """OMPL's and riskplan's per-run properties of a final path (controls (K, 2), substeps (K,)), by the same
    scoring for every planner: the closed-loop CVaR edge cost, R_traj, and the Monte Carlo collision rate."""
    from riskplan.dynamics import load_model
    from riskplan.evaluation import monte_carlo
    from riskplan.risk import trajectory_risk

    sc = _core.score_path(problem, opts, controls, substeps)
    model = load_model()
    steps = np.repeat(np.asarray(controls, dtype=float), np.asarray(substeps), axis=0)
    x = np.asarray(model.rover_model().rollout_controls(np.asarray(s.start, float), steps, np.zeros((1, 2))))
    dense = np.column_stack([model.rover.dt * np.arange(len(x)), x])
    props = {"solution length": float(np.sum(np.hypot(*np.diff(dense[:, 1:3], axis=0).T))),
             "solution segments": int(len(controls)), "correct solution": bool(sc.valid and sc.reaches_goal),
             "closed loop cost": sc.cost, "closed loop cvar": sc.cvar_sum, "control effort": sc.effort,
             "joint collision risk": trajectory_risk(s, np.asarray(sc.states)),
             "min clearance": float(np.min(s.sdf(dense[:, 1:3]))) if s.obstacles else float("nan")}
    if mc_runs:
        props["mc collision rate"] = monte_carlo(s, dense, runs=mc_runs, seed=seed, model=model).collision_rate
    return props


def peer_case(name: str, seed: int, budgets: list[float], mc_runs: int = 0) -> dict:
    """One (scenario, seed) of table (d); runs in its own process (OMPL's global seed). With mc_runs, each
    planner's final path also gets its OMPL-log properties ("log") and its progress samples."""
    s = riskplan.load_scenario(name)
    problem, opts = build_problem(s), aorrt_options()
    p = plan_aorrt(s, time_limit=max(budgets), seed=seed)
    out = {"aorrt": {"first": p.timings["first_solution_s"],
                     "costs": [cost_at(p.trace, b) if p.has_solution else float("nan") for b in budgets]}}
    if mc_runs:
        run = {"time": p.timings["total_s"], "solved": p.has_solution, "approximate solution": False,
               "status": 6 if p.has_solution else 4, "time to first solution": p.timings["first_solution_s"],
               "graph states": p.stats["nodes"], "iterations": p.stats["iterations"]}
        if p.has_solution:
            run.update(path_properties(s, problem, opts, p.controls, p.substeps, mc_runs, seed))
        out["aorrt"]["log"] = run
        out["aorrt"]["progress"] = [{"time": t, "iterations": int(it), "best cost": c} for t, it, c in p.trace]
    sst_costs, first, last = [], None, None
    for b in budgets:  # SST hands over its path only when solve() returns: one run per budget
        r = _core.run_ompl_planner(problem, opts, "sst", b, seed)
        sc = _core.score_path(problem, opts, r.controls, r.substeps) if r.solved else None
        sst_costs.append(sc.cost if sc is not None and sc.valid and sc.reaches_goal else float("nan"))
        if r.solved and first is None:
            first = b
        last = r
    out["sst"] = {"first": first, "costs": sst_costs}
    r = _core.run_ompl_planner(problem, opts, "rrt", max(budgets), seed)
    c = _core.score_path(problem, opts, r.controls, r.substeps).cost if r.solved else float("nan")
    out["rrt"] = {"first": r.time_s if r.solved else None,
                  "costs": [c if r.solved and r.time_s <= b else float("nan") for b in budgets]}
    if mc_runs:
        for key, run_ in (("sst", last), ("rrt", r)):
            rec = {"time": run_.time_s, "solved": run_.solved, "approximate solution": False,
                   "status": 6 if run_.solved else 4, "iterations": run_.iterations}
            if run_.solved:
                rec.update(path_properties(s, problem, opts, run_.controls, run_.substeps, mc_runs, seed))
            out[key]["log"] = rec
        out["sst"]["progress"] = [{"time": b, "best cost": c} for b, c in zip(budgets, sst_costs) if math.isfinite(c)]
    return out


RUN_PROPERTIES = [("time", "REAL"), ("solved", "BOOLEAN"), ("approximate solution", "BOOLEAN"), ("status", "ENUM"),
                  ("time to first solution", "REAL"), ("iterations", "INTEGER"), ("graph states", "INTEGER"),
                  ("solution length", "REAL"), ("solution segments", "INTEGER"), ("correct solution", "BOOLEAN"),
                  ("closed loop cost", "REAL"), ("closed loop cvar", "REAL"), ("control effort", "REAL"),
                  ("joint collision risk", "REAL"), ("min clearance", "REAL"), ("mc collision rate", "REAL")]
PROGRESS_PROPERTIES = {"aorrt": [("time", "REAL"), ("iterations", "INTEGER"), ("best cost", "REAL")],
                       "sst": [("time", "REAL"), ("best cost", "REAL")], "rrt": []}
PLANNER_NAMES = {"aorrt": "riskplan_AO-RRT", "sst": "control_SST", "rrt": "control_RRT"}


def ompl_logs(out: Path, cases: dict, budgets, seeds, mc_runs: int, started, elapsed: dict) -> None:
    """Write table (d)'s runs as OMPL logs (one experiment per scenario) and their database."""
    from riskplan.evaluation.ompl_log import BenchmarkLog, PlannerRuns, write_benchmark_db, write_ompl_log

    logs = []
    opts = aorrt_options().to_dict()
    for name, per_seed in cases.items():
        planners_ = []
        for key in ("aorrt", "sst", "rrt"):
            common = {"budget_s": max(budgets), "seeds": f"{seeds[0]}..{seeds[-1]}"}
            if key != "aorrt":
                common["ompl_version"] = _core.ompl_version()
            if key == "aorrt":
                common.update({k: opts[k] for k in ("risk_weight", "alpha", "goal_bias", "extension_candidates")
                               if k in opts})
            runs = [case[key]["log"] for case in per_seed]
            progress = [case[key].get("progress", []) for case in per_seed] if PROGRESS_PROPERTIES[key] else []
            planners_.append(PlannerRuns(PLANNER_NAMES[key], common, RUN_PROPERTIES, runs, PROGRESS_PROPERTIES[key],
                                         progress))
        logs.append(BenchmarkLog(
            experiment=f"riskplan_{name}", planners=planners_, time_limit_s=max(budgets), memory_limit_mb=0.0,
            runs_per_planner=len(seeds), total_time_s=elapsed[name], seed=seeds[0], host=platform.node(),
            date=started, setup=f"scenario {name}; AO-RRT against OMPL's SST and RRT on riskplan's control space; "
                                f"every path scored by riskplan._core.score_path; Monte Carlo {mc_runs} runs",
            cpuinfo=f"{platform.machine()} {platform.processor()}", version=riskplan.__version__,
            properties={"mc_runs": ("INTEGER", mc_runs), "seeds": ("INTEGER", len(seeds))}))
    stem = out.with_suffix("")
    for name, log in zip(cases, logs):
        path = write_ompl_log(stem.parent / f"{stem.name}_{name}.log", log)
        print(f"    wrote {path}")
    db = write_benchmark_db(stem.with_suffix(".db"), logs)
    print(f"    wrote {db} (OMPL benchmark database: {len(logs)} experiments)")


def planners(scenarios, seeds, budgets, ompl_log: Path | None = None, mc_runs: int = 0):
    print(f"\n(d) planners, {len(seeds)} seeds (one process each), budgets {budgets} s; cost = closed-loop CVaR edge "
          f"cost (effort + time + w_risk CVaR), medians over solved runs")
    head = f"{'scenario':10s} {'planner':7s} {'success':>8s} {'t_first (s)':>11s} " + " ".join(
        f"{'cost@' + format(b, 'g') + 's':>10s}" for b in budgets)
    print(head)
    print("-" * len(head))
    summary, cases, elapsed = {}, {}, {}
    started = datetime.now()
    for name in scenarios:
        rows = {"aorrt": [], "sst": [], "rrt": []}
        t_scenario = time.perf_counter()
        for seed in seeds:
            extra = ["--mc-runs", str(mc_runs)] if ompl_log else []
            proc = subprocess.run([sys.executable, __file__, "--peer-case", name, str(seed), "--budgets",
                                   *map(str, budgets), *extra], capture_output=True, text=True, check=True)
            case = json.loads(proc.stdout.strip().splitlines()[-1])
            cases.setdefault(name, []).append(case)
            for planner in rows:
                rows[planner].append((case[planner]["first"], case[planner]["costs"]))
        for planner, runs in rows.items():
            firsts = [f for f, _ in runs if f is not None]
            succ = np.mean([any(np.isfinite(c)) for _, c in runs])
            costs = np.array([c for _, c in runs], dtype=float)
            med = [float(np.nanmedian(costs[:, j])) if np.isfinite(costs[:, j]).any() else float("nan")
                   for j in range(len(budgets))]
            summary[(name, planner)] = med
            tf = f"{statistics.median(firsts):11.3f}" if firsts else f"{'-':>11s}"
            tag = "<=" if planner == "sst" else "  "
            print(f"{name:10s} {planner:7s} {succ:8.0%} {tag}{tf[2:] if tag.strip() else tf} " +
                  " ".join(f"{m:10.3f}" for m in med))
        elapsed[name] = time.perf_counter() - t_scenario
    print("SST hands over its path only when solve() returns, so its t_first is the smallest budget that solved.")
    for name in scenarios:
        a, s = summary[(name, "aorrt")][0], summary[(name, "sst")][-1]
        verdict = "better" if a < s else "NOT better"
        print(f"    {name}: AO-RRT at {budgets[0]:g} s {a:.3f} vs SST at {budgets[-1]:g} s {s:.3f}: {verdict}")
    if ompl_log:
        ompl_logs(ompl_log, cases, budgets, seeds, mc_runs, started, elapsed)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--peer-case", nargs=2, metavar=("SCENARIO", "SEED"), help=argparse.SUPPRESS)
    ap.add_argument("--budgets", nargs="+", type=float, default=None,
                    help="table (d)'s time budgets (s); default 0.25 1 4 (--quick: 0.25 1)")
    ap.add_argument("--tables", default="abcd", help="which tables to run, e.g. 'd' (default: abcd)")
    ap.add_argument("--scenarios", nargs="+", default=None, help="table (d)'s scenarios (default: every bundled one)")
    ap.add_argument("--ompl-log", type=Path, metavar="OUT.log",
                    help="also write table (d) in OMPL's benchmark log format (OUT_<scenario>.log) and its SQLite "
                         "database (OUT.db) for Planner Arena")
    ap.add_argument("--mc-runs", type=int, default=200,
                    help="Monte Carlo runs per final path for the log's 'mc collision rate' (default 200)")
    args = ap.parse_args()
    if args.peer_case:
        print(json.dumps(peer_case(args.peer_case[0], int(args.peer_case[1]), args.budgets, args.mc_runs)))
        return
    if set(args.tables) - set("abcd"):
        ap.error(f"--tables: letters of abcd, got {args.tables!r}")
    if args.ompl_log and "d" not in args.tables:
        ap.error("--ompl-log writes table (d): include d in --tables")
    if args.mc_runs < 1:
        ap.error("--mc-runs must be >= 1")
    n_seeds = args.seeds or (3 if args.quick else 10)
    budgets = args.budgets or ([0.25, 1.0] if args.quick else [0.25, 1.0, 4.0])
    if "a" in args.tables:
        edge_throughput(args.repeats)
    if "b" in args.tables:
        demo_stage(3 if args.quick else 5)
    if "c" in args.tables:
        nn_scaling([1000, 10000] if args.quick else [1000, 10000, 100000])
    if "d" in args.tables:
        scenarios = args.scenarios or sorted(riskplan.bundled_scenarios())
        planners(scenarios, list(range(1, n_seeds + 1)), budgets, args.ompl_log, args.mc_runs if args.ompl_log else 0)


if __name__ == "__main__":
    main()
