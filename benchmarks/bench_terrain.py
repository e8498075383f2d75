"""Terrain the model never saw (issue #33): how well M covers the learned model's errors on each ground-truth plant,
with and without adaptive conformal inference, how fast the shift detector fires, and how often it fires falsely.

1. **Coverage of M after 30 s of driving** on each terrain (riskplan.dynamics.simulator.TERRAINS), from the
   rover's own log (the excitation commands of the training logs, ``--seeds`` seeds, ``--minutes`` of driving):
   the fraction of errors after the first 30 s inside the calibrated M ("fixed"), and inside the online set
   (riskplan.dynamics.online_conformal.OnlineConformal, each error scored against the set made from the errors before it).
2. **Detector and collisions**, while driving (riskplan.drive on the bundled and generated worlds): seconds from the ground's
   change (``terrain_change_s`` 20 s after the start, training -> sand or side-slope) to the first alarm; and over
   drives on the training terrain alone totalling at least ``--quiet-minutes``, the alarms (goal: none in 10
   minutes); the same drives' collisions and statuses with adaptation and without it (the calibrated M throughout).
   The same detector on the excitation logs is shown beside it: harsher commands than a drive's.
3. **collision_probability against the Monte Carlo on each plant**: the bundled plans (AO-RRT, seed 1) validated by
   ``--mc-runs`` runs on each plant; the prediction is made with the calibrated M (what a rover that does not
   adapt believes).

    .venv/bin/python benchmarks/bench_terrain.py | tee benchmarks/results_terrain.txt

"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import riskplan
from riskplan.driving.options import AdaptiveOptions
from riskplan.dynamics.online_conformal import OnlineConformal
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics.simulator import TERRAINS, excitation, simulate

ROOT = Path(__file__).resolve().parents[1]
CHUNK_S = 1.0   # the drive loop's cycle: the online set takes its log a cycle at a time


def _log(terrain_names_s: list, seed: int, model) -> dict:
    """One log across terrains [(name, seconds)], each continued from the last one's true state."""
    rng = np.random.default_rng(seed)
    cols, x0, t0 = {}, None, 0.0
    for name, seconds in terrain_names_s:
        plant = TERRAINS[name]
        cmds = excitation(seconds, plant.sample_rate, model.rover, rng)
        log = simulate(cmds, plant, rng, x0=x0)
        x0 = log["true_state"][-1]
        log["t"] = log["t"] + t0
        t0 = float(log["t"][-1]) + 1.0 / plant.sample_rate
        for k in ("t", "v_x", "omega", "v_cmd", "omega_cmd", "x", "y", "theta"):
            cols.setdefault(k, []).append(log[k])
    return {k: np.concatenate(v) for k, v in cols.items()}


def _online(log: dict, model, conformal, options=AdaptiveOptions()):
    rate = TERRAINS["training"].sample_rate
    on = OnlineConformal(model, conformal, options, rate, TERRAINS["training"].meas_pos)
    per = int(round(CHUNK_S * rate))
    marks = []
    for a in range(0, len(log["t"]), per):
        on.add({k: v[a:a + per] for k, v in log.items()})
        marks.append((float(log["t"][min(a + per, len(log["t"])) - 1]), dict(on.coverage())))
    return on, marks


def coverage_after(marks, after_s: float) -> dict:
    """Coverage of the errors scored after ``after_s`` s, from the cumulative counts at each chunk."""
    before = next((c for t, c in marks if t >= after_s), marks[-1][1])
    end = marks[-1][1]
    n = end["errors"] - before["errors"]
    if n <= 0:
        return {"adaptive": None, "fixed": None, "errors": 0}

    def part(key):
        inside_end = np.array(end[key]) * end["errors"]
        inside_before = np.array(before[key]) * before["errors"]
        return ((inside_end - inside_before) / n).tolist()
    return {"adaptive": part("adaptive"), "fixed": part("fixed"), "errors": n}


def _drive_worlds() -> list:
    from riskplan.scenario import scenario_from_dict
    from riskplan.scenario.generate import generate_scenario

    out = [(name, riskplan.load_scenario(name)) for name in ("paper", "corridor")]
    out += [(f"generated-{s}", scenario_from_dict(generate_scenario(s), source=f"generated-{s}"))
            for s in range(801, 806)]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--minutes", type=float, default=2.0, help="driving per terrain for the coverage (default 2)")
    ap.add_argument("--quiet-minutes", type=float, default=10.0, help="training terrain for false alarms")
    ap.add_argument("--mc-runs", type=int, default=1000)
    args = ap.parse_args()
    t_start = time.perf_counter()
    model, conformal = load_model(), load_conformal()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    print(f"bench_terrain: commit {commit}, {platform.machine()}, seeds {args.seeds}")
    print("\n## Coverage of M after 30 s of driving (linear, angular)\n")
    print("| terrain | without adaptation | with adaptation (ACI) | errors |")
    print("| --- | --- | --- | --- |")
    for name in TERRAINS:
        fixed, adaptive, n = [], [], 0
        for s in range(args.seeds):
            _, marks = _online(_log([(name, 60 * args.minutes)], 500 + s, model), model, conformal)
            cov = coverage_after(marks, 30.0)
            fixed.append(cov["fixed"])
            adaptive.append(cov["adaptive"])
            n += cov["errors"]
        f, a = np.mean(fixed, axis=0), np.mean(adaptive, axis=0)
        print(f"| {name} | {100 * f[0]:.1f}%, {100 * f[1]:.1f}% | {100 * a[0]:.1f}%, {100 * a[1]:.1f}% | {n} |")
    print("\n## The shift detector, while driving\n")
    from riskplan.driving import DriveOptions, drive
    worlds = _drive_worlds()
    print("| change | seconds from the change to the first alarm, per drive | goal |")
    print("| --- | --- | --- |")
    outcomes = {}  # (terrain, adaptation) -> drive statuses and collisions
    for name in [n for n in TERRAINS if n != "training"]:
        times = []
        for w, (label, sc) in enumerate(worlds[:args.seeds]):
            for adapt in (True, False):
                options = DriveOptions(terrain_after=name, terrain_change_s=20.0, max_time_s=90.0,
                                       adaptive=AdaptiveOptions(enabled=adapt))
                r = drive(sc, options, seed=w + 1, model=model, conformal=conformal)
                outcomes.setdefault((name, adapt), []).append((r.status, r.summary["collisions"]))
                if adapt:
                    shift = r.summary["terrain_shift_t"]
                    moved = r.summary["cycles"] > 20
                    times.append(None if shift is None else shift - 20.0 if moved else "stopped before")
        shown = ", ".join("none" if t is None else t if isinstance(t, str) else f"{t:.1f}" for t in times)
        ok = all(isinstance(t, float) and 0 <= t <= 10 for t in times)
        print(f"| training -> {name} at 20 s | {shown} | within 10 s: {'met' if ok else 'NOT met'} |")
    driven, alarms, k = 0.0, [], 0
    while driven < 60 * args.quiet_minutes and k < 4 * len(worlds):
        label, sc = worlds[k % len(worlds)]
        r = drive(sc, DriveOptions(max_time_s=120.0), seed=100 + k, model=model, conformal=conformal)
        driven += r.summary["cycles"] * DriveOptions().cycle_s
        if r.summary["terrain_shift_t"] is not None:
            alarms.append(f"{label} seed {100 + k} at {r.summary['terrain_shift_t']:.0f} s")
        k += 1
    print(f"| training only, {driven / 60:.1f} min over {k} drives | alarms: {', '.join(alarms) or 'none'} | none: "
          f"{'met' if not alarms else 'NOT met'} |")
    print("\n## Drives on the shifted plants (the ground changes 20 s after the start; at most 90 s)\n")
    print("| terrain | adaptation | drives | collisions | reached | statuses |")
    print("| --- | --- | --- | --- | --- | --- |")
    for (name, adapt), runs in outcomes.items():
        statuses = {}
        for status, _ in runs:
            statuses[status] = statuses.get(status, 0) + 1
        print(f"| {name} | {'ACI' if adapt else 'off (calibrated M)'} | {len(runs)} | "
              f"{sum(c for _, c in runs)} | {statuses.get('reached', 0)} | "
              f"{', '.join(f'{k} {v}' for k, v in sorted(statuses.items()))} |")
    print("\nOn the excitation logs of the training set (harsher than a drive's commands):\n")
    print("| change | seconds to the first alarm, per seed |")
    print("| --- | --- |")
    for name in [n for n in TERRAINS if n != "training"]:
        times = []
        for s in range(args.seeds):
            on, _ = _online(_log([("training", 30.0), (name, 60.0)], 600 + s, model), model, conformal)
            times.append(None if on.shift_t is None else on.shift_t - 30.0)
        print(f"| training -> {name} | {', '.join('none' if t is None else f'{t:.1f}' for t in times)} |")
    quiet = []
    for s in range(args.seeds):
        on, _ = _online(_log([("training", 60 * args.quiet_minutes)], 700 + s, model), model, conformal)
        quiet.append(on.shift_t)
    print(f"| training only, {args.quiet_minutes:g} min | first alarm: "
          f"{', '.join('none' if t is None else f'{t:.0f} s' for t in quiet)} |")
    print(f"\n## collision_probability against the Monte Carlo on each plant ({args.mc_runs} runs)\n")
    from riskplan.evaluation.validation import validate_plan
    from riskplan.planning import plan_aorrt
    print("| plan | predicted (calibrated M) | " + " | ".join(f"MC rate on {n}" for n in TERRAINS) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in TERRAINS) + " |")
    for scen in sorted(riskplan.bundled_scenarios()):
        sc = riskplan.load_scenario(scen)
        plan = plan_aorrt(sc, model, conformal, max_iterations=6000, time_limit=300.0, seed=1)
        if not plan.has_solution:
            continue
        cells = []
        for name, plant in TERRAINS.items():
            v = validate_plan(sc, plan.dense, args.mc_runs, 1, model, terrain=plant)
            cells.append(f"{v['collision_rate']:.3f} [{v['ci95'][0]:.3f}, {v['ci95'][1]:.3f}]")
        print(f"| {scen} (AO-RRT) | {plan.metrics['collision_probability']:.3f} | " + " | ".join(cells) + " |")
    print(f"\n{time.perf_counter() - t_start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
