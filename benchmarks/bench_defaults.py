"""Are the defaults risk-aware on maps nobody tuned for? (issue #15)

On a suite of generated maps (riskplan scenarios generate, seeds 1..N, the
generator's defaults) plus the bundled scenarios, plan every map end to end
(AO-RRT, then SCP with its defaults) with

- the defaults a user gets with no flags (AO-RRT w_risk and alpha as
  AoRrtOptions documents them), and
- a grid of (w_risk, alpha) for AO-RRT,

all with the same iteration budget and seed, and report per map the default's
refined R_traj against the best of the grid, and the fraction of maps where
the default is within max(2 x best, best + 0.01) (the issue's goal: >= 90%).

    .venv/bin/python benchmarks/bench_defaults.py [--maps 20] [--iterations 12000] [--seed 1] \
        [--out benchmarks/results_defaults.json] | tee benchmarks/results_defaults.txt
    # held-out maps, to check a setting chosen on the first suite:
    .venv/bin/python benchmarks/bench_defaults.py --first-map 21 --no-bundled \
        --out benchmarks/results_defaults_heldout.json | tee benchmarks/results_defaults_heldout.txt

A full run plans 13 settings per map (about an hour per suite on 2 cores).
``--reuse FILE`` takes the plans of settings already in an earlier run's JSON
(matched by their (w_risk, alpha), with the same iteration budget, seed and
maps) and plans only the settings it lacks: after a change of the defaults,
only the new default is planned. The header says which settings were reused
and from which file; reuse is only valid while the planning code is
otherwise unchanged, so a code change needs a full run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import riskplan
from riskplan.experiments.case import PlanCase, run_case
from riskplan.experiments.executors import run_tasks
from riskplan.planning import aorrt_options
from riskplan.scenario.generate import generate_scenario

GRID_WEIGHTS = (0.0, 5.0, 20.0, 50.0, 100.0)
GRID_ALPHAS = (0.1, 0.03, 0.01)


def suite(n_maps: int, first: int = 1, bundled: bool = True) -> dict:
    maps = {f"generated-{s}": generate_scenario(s) for s in range(first, first + n_maps)}
    for name, path in (sorted(riskplan.bundled_scenarios().items()) if bundled else ()):
        maps[name] = riskplan.load_scenario(path).to_dict()
    return maps


def configs() -> dict:
    """{name: AO-RRT overrides}: "default" (no overrides) and the grid points other than the default.
    alpha does not change a risk-neutral plan, so w_risk 0 has one point."""
    d = aorrt_options()
    out = {"default": {}}
    for w in GRID_WEIGHTS:
        for a in (GRID_ALPHAS if w > 0 else GRID_ALPHAS[:1]):
            if (w, a) != (d.risk_weight, d.alpha):  # the default itself is not a grid point
                out[f"w{w:g}_a{a:g}"] = {"risk_weight": w, "alpha": a}
    return out


def settings_of(grid: dict) -> dict:
    """{name: [w_risk, alpha]} of every configuration, the default's included."""
    d = aorrt_options()
    return {c: [float(over.get("risk_weight", d.risk_weight)), float(over.get("alpha", d.alpha))]
            for c, over in grid.items()}


def stored_commit(path: Path) -> str:
    """The last commit that changed ``path`` (short hash), or "uncommitted"."""
    import subprocess
    out = subprocess.run(["git", "log", "-1", "--format=%h", "--", str(path.resolve())], capture_output=True,
                         text=True, cwd=Path(__file__).parent)
    commit = out.stdout.strip()
    if not commit:
        return "uncommitted"
    dirty = subprocess.run(["git", "diff", "--quiet", "--", str(path.resolve())], cwd=Path(__file__).parent).returncode
    return commit + (" plus uncommitted changes" if dirty else "")


def reusable(path: Path, maps: dict, grid: dict, iterations: int, seed: int) -> dict:
    """{config name: {map: refined R_traj}} of this run's grid points that the earlier run ``path`` planned
    with the same (w_risk, alpha), iteration budget and seed, on the same maps. The default is always planned
    afresh (it is what the benchmark measures); where the earlier run has its setting too, that run's plans
    come back under "stored default", to check that they reproduce."""
    stored = json.loads(path.read_text())
    if stored.get("iterations") != iterations or stored.get("seed") != seed:
        raise SystemExit(f"{path}: planned with {stored.get('iterations')} iterations and seed {stored.get('seed')}, "
                         f"this run uses {iterations} and {seed}: nothing to reuse")
    if "settings" not in stored:
        raise SystemExit(f"{path}: no 'settings' field (written before --reuse existed): run in full")
    by_setting = {tuple(v): name for name, v in stored["settings"].items()}
    rows = {r["map"]: r["all"] for r in stored["rows"]}
    if set(rows) != set(maps):
        raise SystemExit(f"{path}: its maps differ from this suite's ({sorted(set(rows) ^ set(maps))})")
    out = {}
    for c, setting in settings_of(grid).items():
        old = by_setting.get(tuple(setting))
        if old is not None:
            out["stored default" if c == "default" else c] = {m: rows[m][old] for m in maps}
    return out


def within(value: float, best: float) -> bool:
    """The issue's bar: value <= max(2 best, best + 0.01); a map without a plan (inf) never is."""
    return value < float("inf") and value <= max(2 * best, best + 0.01)


def final_risk(record) -> float:
    if record is None or not record["final_stage"]:
        return float("inf")
    return float(record["stages"][record["final_stage"]]["metrics"]["joint_collision_risk"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--maps", type=int, default=20)
    ap.add_argument("--first-map", type=int, default=1,
                    help="generator seed of the first map (21 for the held-out suite of seeds 21..40)")
    ap.add_argument("--no-bundled", action="store_true", help="generated maps only")
    ap.add_argument("--iterations", type=int, default=12000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", type=Path, default=None, help="also write every map's numbers as JSON")
    ap.add_argument("--settings", default=None,
                    help="comma-separated configuration names to plan (e.g. default,w5_a0.1): a cheaper check at "
                         "other seeds; 'best' is then the best of these only")
    ap.add_argument("--reuse", type=Path, default=None,
                    help="an earlier run's JSON: its settings' plans are reused, only the others are planned")
    args = ap.parse_args()
    maps, grid = suite(args.maps, args.first_map, not args.no_bundled), configs()
    if args.settings:
        wanted = args.settings.split(",")
        unknown = sorted(set(wanted) - set(grid))
        if unknown or "default" not in wanted:
            raise SystemExit(f"--settings: unknown {unknown} or no 'default'; the names are {', '.join(grid)}")
        grid = {c: grid[c] for c in wanted}
    reused = reusable(args.reuse, maps, grid, args.iterations, args.seed) if args.reuse else {}
    budget = {"max_iterations": args.iterations, "time_limit": 300.0, "seed": args.seed}
    cases = [PlanCase(label=c, seed=args.seed, scenario=doc, aorrt={**budget, **over}, refiner="scp",
                      refine={"progress": False}, mc_runs=0, tag={"map": m, "config": c})
             for m, doc in maps.items() for c, over in grid.items() if c not in reused]
    stored_default = reused.pop("stored default", None)
    t0 = time.perf_counter()
    run = run_tasks(run_case, cases, workers=args.workers, progress=False, desc="defaults")
    elapsed = time.perf_counter() - t0
    risk = {m: {} for m in maps}
    for case, record in zip(cases, run.results):
        risk[case.tag["map"]][case.tag["config"]] = final_risk(record)
    for c, by_map in reused.items():
        for m, value in by_map.items():
            risk[m][c] = value
    risk = {m: {c: by[c] for c in grid} for m, by in risk.items()}  # the grid's order
    d = aorrt_options()
    print(f"defaults suite: {len(maps)} maps ({args.maps} generated from seed {args.first_map} + "
          f"{len(maps) - args.maps} bundled), "
          f"{len(grid)} AO-RRT settings each, {args.iterations} iterations, seed {args.seed}, then SCP (defaults); "
          f"{len(cases)} plans in {elapsed:.0f} s on {args.workers or 'default'} workers; {len(run.errors)} errors")
    if reused:
        print(f"reused from {args.reuse.name} as it was at commit {stored_commit(args.reuse)} (same settings, budget "
              f"and seed; planning code otherwise unchanged): "
              f"{', '.join(reused)}; planned now: {', '.join(c for c in grid if c not in reused)}")
    if stored_default is not None:
        same = sum(risk[m]["default"] == v or abs(risk[m]["default"] - v) <= 1e-9 * max(1.0, abs(v))
                   for m, v in stored_default.items())
        print(f"the default's setting was in the reused run too: its refined R_traj reproduces there on {same} of "
              f"{len(stored_default)} maps")
    print(f"default: w_risk {d.risk_weight:g}, alpha {d.alpha:g}; "
          + (f"only the settings {', '.join(grid)} ('best' is the best of these)" if args.settings else
             f"grid w_risk {GRID_WEIGHTS} x alpha {GRID_ALPHAS}"))
    head = f"{'map':14s} {'default':>10s} {'best':>10s} {'best setting':>14s} {'ok':>3s}"
    print(head)
    print("-" * len(head))
    ok_count, rows = 0, []
    inf = float("inf")
    unplanned = [m for m, by in risk.items() if min(by.values()) == inf]  # no setting planned: nothing to compare
    for m, by in risk.items():
        best_cfg = min((c for c in by if c != "default"), key=lambda c: by[c])
        best, dflt = by[best_cfg], by["default"]
        ok = bool(m not in unplanned and within(dflt, best))
        ok_count += ok
        rows.append({"map": m, "default": dflt, "best": best, "best_setting": best_cfg,
                     "ok": None if m in unplanned else ok, "all": by})
        note = ("  (no setting planned within the budget: not counted)" if m in unplanned else
                "  (no plan within the budget)" if dflt == inf else "")
        print(f"{m:14s} {dflt:10.3g} {best:10.3g} {best_cfg:>14s} {'-' if m in unplanned else 'yes' if ok else 'NO':>3s}"
              + note)
    compared = len(risk) - len(unplanned)
    frac = ok_count / compared
    print(f"default within max(2 x best, best + 0.01) on {ok_count} of {compared} maps ({frac:.0%}); goal >= 90%"
          + (f"; {len(unplanned)} map(s) where no setting found a plan are not counted ({', '.join(unplanned)})"
             if unplanned else ""))
    per_cfg = {c: statistics.median(by[c] for by in risk.values()) for c in grid}
    print(f"maps (of {compared}) where each setting is within the goal's bound of the best of all: " + ", ".join(
        f"{c} {sum(within(by[c], min(by.values())) for m, by in risk.items() if m not in unplanned)}" for c in grid))
    print("median refined R_traj per setting: " + ", ".join(f"{c} {v:.3g}" for c, v in per_cfg.items()))
    if args.out:
        args.out.write_text(json.dumps({"rows": rows, "fraction_ok": frac, "iterations": args.iterations,
                                        "seed": args.seed, "grid": list(grid), "settings": settings_of(grid),
                                        "reused_from": str(args.reuse.name) if args.reuse else None}, indent=1))
    return 0 if not run.errors else 1


if __name__ == "__main__":
    sys.exit(main())
