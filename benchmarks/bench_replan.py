"""AO-RRT that replans (issue #30): a tree kept across a moving start and new obstacles, against a cold plan.

Trials: the bundled scenarios and 10 generated maps (riskplan.scenario.generate, seeds 101-110), 5 AO-RRT seeds
each. In each trial:

1. a cold plan of 12 000 iterations (the demo's budget; riskplan's default options);
2. the rover advances 1 m along it (the committed prefix ends at that dense substep of the plan);
3. 1-3 new rocks appear near the rest of the route (``obstacles_near_route``, seeded by the trial);
4. warm: the kept tree is advanced, updated and grown in chunks of 250 iterations, up to 2 000;
5. cold: fresh 12 000-iteration plans from the advanced state on the new map, for the trial's seed (the
   reference of the goal) and for seeds 1-5 (their median: the typical cold plan, since one cold plan's cost
   varies several-fold across seeds).

A trial meets the goal when the warm tree's cost is within 5% of the trial's cold plan after at most 2 000
iterations (reported against the median cold plan too). Also measured, side by side in this run:

- iterations per second with 2 threads against 1 (paper, 12 000 iterations, the same plan; medians);
- memory over 1 000 advance / update / plan cycles (max RSS growth after the first 100 cycles);
- the on-board service's round trip against the binding for the same 2 000-iteration replan (when built).

Run: ``OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/bench_replan.py | tee benchmarks/results_replan.txt``
(``--quick``: 2 generated maps and 2 seeds). OpenBLAS's idle threads would otherwise spin on the cores the
planner's threads need.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import riskplan
from riskplan import _core
from riskplan.planning import aorrt_options
from riskplan.planning.replan import Replanner
from riskplan.scenario import scenario_from_dict
from riskplan.scenario.generate import generate_scenario, obstacles_near_route

COLD = 12000
WARM = 2000
CHUNK = 250
ADVANCE_M = 1.0
COLD_SEEDS = (1, 2, 3, 4, 5)


def maps(generated: int):
    for name in sorted(riskplan.bundled_scenarios()):
        yield name, riskplan.load_scenario(name)
    for s in range(101, 101 + generated):
        yield f"generated-{s}", scenario_from_dict(generate_scenario(s), source=f"generated-{s}")


def along(dense, metres: float):
    """(time s, state (5,)) of the first dense substep at least ``metres`` along the path."""
    d = np.asarray(dense)
    dist = np.r_[0.0, np.cumsum(np.hypot(np.diff(d[:, 1]), np.diff(d[:, 2])))]
    i = min(int(np.searchsorted(dist, metres)), len(d) - 1)
    return float(d[i, 0]), d[i, 1:].copy(), i


def trial(scenario, seed: int, trial_id: int) -> dict:
    options = aorrt_options(seed=seed, max_iterations=COLD, time_limit=600.0)
    warm = Replanner(scenario, options)
    first = warm.plan(COLD)
    if not first.has_solution:
        return {"status": "no cold plan"}
    t, x, i = along(first.dense, ADVANCE_M)
    if i >= len(first.dense) - 1:
        return {"status": "plan shorter than the advance"}
    rng = np.random.default_rng(trial_id)
    doc = obstacles_near_route(scenario, np.asarray(first.dense)[i:, 1:3], int(rng.integers(1, 4)), seed=trial_id)
    doc["start"] = x.tolist()
    try:
        moved = scenario_from_dict(doc, source="replan trial")
    except riskplan.ScenarioError:
        return {"status": "advanced state inside a new rock"}
    added = len(moved.obstacles) - len(scenario.obstacles)
    t0 = time.perf_counter()
    adv = warm.advance(x, t)
    upd = warm.update(moved)
    replan_s = time.perf_counter() - t0
    curve, iters, plan = [], 0, warm.current()
    curve.append((0, plan.cost if plan.has_solution else float("nan")))
    t1 = time.perf_counter()
    while iters < WARM:
        plan = warm.plan(CHUNK)
        iters += CHUNK
        curve.append((iters, plan.cost if plan.has_solution else float("nan")))
    warm_s = time.perf_counter() - t1
    # the cold references: the trial's own seed, and the typical cold plan (the median over COLD_SEEDS seeds:
    # one cold AO-RRT plan's cost varies by a factor of several across seeds)
    colds = {s: Replanner(moved, aorrt_options(seed=s, max_iterations=COLD, time_limit=600.0)).plan(COLD)
             for s in sorted({seed, *COLD_SEEDS})}
    cold = colds[seed]
    if not cold.has_solution:
        return {"status": "no cold plan on the new map", "added": added}
    typical = float(np.median([c.cost for c in colds.values() if c.has_solution]))

    def first_within(reference):
        within = [n for n, c in curve if np.isfinite(c) and c <= 1.05 * reference]
        return within[0] if within else None

    return {"status": "ok", "added": added, "kept": adv["kept"], "dropped": adv["dropped"] + upd["dropped"],
            "rechecked": upd["rechecked"], "recosted": upd["recosted"], "reconnected": adv["reconnected"],
            "cold_cost": cold.cost, "cold_median_cost": typical,
            "warm_cost": plan.cost if plan.has_solution else float("nan"),
            "iterations_to_5pct": first_within(cold.cost), "iterations_to_5pct_of_median": first_within(typical),
            "replan_s": replan_s, "warm_s": warm_s, "cold_s": cold.timings["total_s"], "curve": curve}


def thread_speedup(repeats: int = 5) -> tuple:
    s = riskplan.load_scenario("paper")
    from riskplan.planning import build_problem
    problem = build_problem(s)
    times = {1: [], 2: []}
    costs = set()
    for _ in range(repeats):
        for threads in (1, 2):
            o = aorrt_options(seed=1, max_iterations=COLD, time_limit=600.0, threads=threads)
            t0 = time.perf_counter()
            r = _core.AoRrtPlanner(problem, o).plan()
            times[threads].append(time.perf_counter() - t0)
            costs.add(round(r.cost, 12))
    return statistics.median(times[1]), statistics.median(times[2]), len(costs) == 1


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def memory_cycles(cycles: int) -> tuple:
    """RSS (MB) after each advance / update / plan cycle on corridor: 200 iterations a cycle, max_nodes 20 000,
    rocks moved every cycle, the rover advancing 0.3 m a cycle and sent back to the start at the goal."""
    base = riskplan.load_scenario("corridor")
    options = aorrt_options(seed=3, max_iterations=200, time_limit=600.0, max_nodes=20000)
    r = Replanner(base, options)
    plan = r.plan(3000)
    rss = []
    for c in range(cycles):
        if plan.has_solution and len(plan.dense) > 8:
            t, x, _ = along(plan.dense, 0.3)
        else:
            t, x = 0.0, np.asarray(base.start)
        r.advance(x, t)
        doc = base.to_dict()
        doc["start"] = list(map(float, r.start))
        if plan.has_solution:
            doc = obstacles_near_route(scenario_from_dict(doc), plan.dense[:, 1:3], 2, seed=c)
        try:
            r.update(scenario_from_dict(doc))
        except riskplan.ScenarioError:
            pass
        plan = r.plan(200)
        if plan.has_solution and base.in_goal(plan.states[0]):
            r.advance(np.asarray(base.start), 0.0)
        rss.append(rss_mb())
    return rss


def service_round_trip(repeats: int = 5):
    """(binding s, service s) of the same 2 000-iteration replan, medians; None when riskplan_plan is absent."""
    from riskplan.planning.service import PlannerService, onboard_tool
    if onboard_tool() is None:
        return None
    s = riskplan.load_scenario("paper")
    options = aorrt_options(seed=1, max_iterations=WARM, time_limit=600.0)
    binding, service = [], []
    with PlannerService(s, options) as svc:
        for _ in range(repeats):
            r = Replanner(s, options)
            t0 = time.perf_counter()
            r.plan(WARM, fresh=True)
            binding.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            svc.plan(iterations=WARM, fresh=True)
            service.append(time.perf_counter() - t0)
    return statistics.median(binding), statistics.median(service)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", type=int, default=None)
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--json", type=Path, default=Path(__file__).with_name("results_replan.json"))
    args = ap.parse_args()
    seeds = args.seeds or (2 if args.quick else 5)
    generated = 2 if args.quick else 10
    print(f"riskplan {riskplan.__version__}, {os.cpu_count()} CPUs; OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}; cold {COLD}, warm <= {WARM} iterations "
          f"(chunks of {CHUNK}), advance {ADVANCE_M:g} m, 1-3 new rocks\n")
    rows, trial_id = [], 0
    print(f"{'map':14s} {'seed':>4s} {'new':>3s} {'kept':>6s} {'dropped':>7s} {'rechk':>5s} {'recost':>6s} "
          f"{'cold J':>8s} {'median':>8s} {'warm J':>8s} {'its to 5%':>9s} {'of median':>9s} {'replan ms':>9s} "
          f"{'warm s':>6s} {'cold s':>6s}")
    for name, scenario in maps(generated):
        for seed in range(1, seeds + 1):
            trial_id += 1
            row = {"map": name, "seed": seed, **trial(scenario, seed, trial_id)}
            rows.append(row)
            if row["status"] != "ok":
                print(f"{name:14s} {seed:4d} {row['status']}")
                continue
            its, itm = row["iterations_to_5pct"], row["iterations_to_5pct_of_median"]
            print(f"{name:14s} {seed:4d} {row['added']:3d} {row['kept']:6d} {row['dropped']:7d} {row['rechecked']:5d} "
                  f"{row['recosted']:6d} {row['cold_cost']:8.3f} {row['cold_median_cost']:8.3f} "
                  f"{row['warm_cost']:8.3f} {'-' if its is None else its:>9} {'-' if itm is None else itm:>9} "
                  f"{1e3 * row['replan_s']:9.1f} {row['warm_s']:6.2f} {row['cold_s']:6.2f}", flush=True)
    ok = [r for r in rows if r["status"] == "ok"]
    met = [r for r in ok if r["iterations_to_5pct"] is not None]
    print(f"\nwithin 5% of the cold {COLD}-iteration plan in <= {WARM} iterations: {len(met)} of {len(ok)} trials "
          f"({100 * len(met) / max(1, len(ok)):.0f}%; goal >= 80%); median iterations to 5%: "
          f"{statistics.median([r['iterations_to_5pct'] for r in met]) if met else float('nan')}; "
          f"{len(rows) - len(ok)} trials without a cold reference")
    met_median = [r for r in ok if r["iterations_to_5pct_of_median"] is not None]
    better = sum(r["warm_cost"] <= r["cold_cost"] for r in ok)
    print(f"within 5% of the median cold plan over seeds {COLD_SEEDS[0]}-{COLD_SEEDS[-1]} in <= {WARM} iterations: "
          f"{len(met_median)} of {len(ok)} ({100 * len(met_median) / max(1, len(ok)):.0f}%); warm no worse than the "
          f"trial's cold plan: {better} of {len(ok)}")
    if ok:
        print(f"advance + update: median {1e3 * statistics.median(r['replan_s'] for r in ok):.1f} ms; warm "
              f"{WARM} iterations median {statistics.median(r['warm_s'] for r in ok):.2f} s against the cold "
              f"{COLD}'s {statistics.median(r['cold_s'] for r in ok):.2f} s")
    t1, t2, same = thread_speedup()
    print(f"iterations/s, 2 threads / 1 thread (paper, {COLD} iterations, medians of 5): {t1 / t2:.2f}x "
          f"({t1:.2f} s against {t2:.2f} s; the same plan: {same}; goal >= 1.7x)")
    rss = memory_cycles(args.cycles)
    after = rss[min(100, len(rss) - 1):]
    print(f"memory over {len(rss)} advance/update/plan cycles (max_nodes 20 000): RSS after cycle 100 "
          f"{after[0]:.1f} MB, max afterwards {max(after):.1f} MB: growth {100 * (max(after) / after[0] - 1):+.1f}% "
          f"(goal <= 5%)")
    rt = service_round_trip()
    if rt is None:
        print("service round trip: riskplan_plan not found (build the package)")
    else:
        print(f"service round trip, {WARM}-iteration replan (medians of 5): binding {rt[0]:.3f} s, service "
              f"{rt[1]:.3f} s: {rt[1] / rt[0]:.2f}x (goal <= 1.15x)")
    args.json.write_text(json.dumps({"rows": rows, "threads": [t1, t2, same], "rss_mb": rss,
                                     "service": rt}, indent=1, default=float))


if __name__ == "__main__":
    sys.exit(main())
