"""Experiment throughput: the same batch of cases (AO-RRT + short SCP +
Monte Carlo on the paper scenario) run serially, on the local process pool
and on a local Ray instance, each from a cold start in a fresh interpreter
(imports and JAX compilation included, as a real run pays them); wall time,
the speed-up over serial, and whether the results agree. Also the SCP's compile reuse:
the second of two cases with different edge counts K in the same bucket
(``riskplan.refine.linearize.K_BUCKET``) pays no compilation.

    .venv/bin/python benchmarks/bench_experiment.py [--cases 4] [--repeats 2] [--no-ray]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

import riskplan
from riskplan.experiments import PlanCase, run_case, run_tasks


def cases(n: int) -> list:
    s = riskplan.load_scenario("paper").to_dict()
    return [PlanCase("bench", seed, s, aorrt={"max_iterations": 4000, "time_limit": 300.0, "risk_weight": 50.0,
                                               "alpha": 0.01},
                     refine={"stop": {"max_iterations": 5}}, mc_runs=300, mc_seed=seed) for seed in range(1, n + 1)]


def key(run) -> list:
    return [(r["stages"]["scp"]["metrics"]["control_cost"], r["stages"]["scp"]["montecarlo"]["collision_rate"])
            for r in run.results]


def one(executor: str, n: int, workers: int):
    """Child mode: run the batch once and print {"wall_s", "key"}."""
    t0 = time.perf_counter()
    run = run_tasks(run_case, cases(n), executor=executor, workers=workers, progress=False)
    print(json.dumps({"wall_s": time.perf_counter() - t0, "key": key(run)}))


def timed(executor: str, n: int, workers: int) -> tuple:
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, __file__, "--one", executor, "--cases", str(n), "--workers", str(workers)],
                         check=True, capture_output=True, text=True).stdout
    doc = json.loads(out.strip().splitlines()[-1])
    return time.perf_counter() - t0, doc["key"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--one", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.one:
        return one(a.one, a.cases, a.workers)
    batch = cases(a.cases)

    # compile reuse inside one process: first case compiles, later ones in the same K bucket do not
    per_case = []
    for c in batch:
        t0 = time.perf_counter()
        r = run_case(c)
        per_case.append((time.perf_counter() - t0, len(r["stages"]["aorrt"]["trajectory"]["controls"])))
    print("serial, one process, case by case (wall s, K):", ", ".join(f"{t:.1f} (K={k})" for t, k in per_case))

    executors = ["serial", "process"] + ([] if a.no_ray else ["ray"])
    times = {e: [] for e in executors}
    results = {}
    for _ in range(a.repeats):
        for e in executors:
            t, k = timed(e, a.cases, a.workers)
            times[e].append(t)
            results[e] = k
    base = statistics.median(times["serial"])
    print(f"{a.cases} cases, {a.workers} workers, cold start each, medians of {a.repeats}:")
    print(f"{'executor':10s} {'wall (s)':>9s} {'speed-up':>9s}  same results as serial")
    for e in executors:
        m = statistics.median(times[e])
        print(f"{e:10s} {m:9.1f} {base / m:9.2f}x  {results[e] == results['serial']}")


if __name__ == "__main__":
    main()
