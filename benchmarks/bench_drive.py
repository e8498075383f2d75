"""Whole missions, every planner side by side in one run (issue #32): does the rover get there safely, and how fast?

Worlds: ``--generated`` generated maps (``scenarios generate``: seeds 201.., densities spread evenly over 0.05-0.20)
plus the bundled ``paper`` and ``corridor``, each drawn with ``--seeds`` seeds (riskplan.drive: one world per
scenario and seed, the rover's captures, drift and slip noise seeded by the same seed). Every planner drives the
same world with the same captures, drift and slip noise (riskplan.driving.peers):

1. ``riskplan``: riskplan's defaults, replanning;
2. ``once``: riskplan planning once, on the first perception, never replanning;
3. ``neutral``: riskplan risk-neutral (w_risk 0), replanning;
4. ``costmap``: a nav2-style costmap (inflation layer) with a grid planner (scipy's Dijkstra), replanning every
   cycle, unknown space free (nav2's default), the same tracker and commit horizon;
5. ``oracle``: riskplan on the true world, fully known.

Per planner: the share of drives that reach the goal, collide or stop safely; time to goal and path length
relative to the oracle (medians over the drives both reached); replans per drive and path flips per 10 m; the
measured planning latency per replan (p50, p99; warm replans, on the kept tree) and as a fraction of the cycle;
the share of cycles in which the rover waited for a plan (and of those, where its route still passed its check);
the predicted collision probability at each adopted plan against the realised collision rate. Drives run through
the experiments' executors (``--executor process`` by default; ``--executor ray --address auto`` on a cluster,
docs/experiments.md).

    .venv/bin/python benchmarks/bench_drive.py --out benchmarks/results_drive.json | tee benchmarks/results_drive.txt

The default run is the one that finishes on this project's 2-core machines in about 16 minutes: 4 generated worlds
and the two bundled ones, one seed, the five planners (30 drives; 114 drives an hour at ef020db). Issue #40's full
run, ``--generated 50 --seeds 2`` (520 drives), needs about 600 an hour to fit in an hour: ``--executor ray`` on
more machines, until a drive simulates that fast.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import riskplan
from riskplan.driving import DriveOptions
from riskplan.driving.peers import PEERS
from riskplan.experiments.executors import EXECUTORS, run_tasks
from riskplan.files import write_json_atomic
from riskplan.planning import aorrt_options
from riskplan.scenario.generate import GeneratorOptions, generate_scenario

ROOT = Path(__file__).resolve().parents[1]


def worlds(generated: int, first_seed: int = 201, densities=(0.05, 0.20)) -> list:
    """[(name, scenario document)]: the bundled paper and corridor, then generated maps of rising density."""
    out = [(name, riskplan.load_scenario(name).to_dict()) for name in ("paper", "corridor")]
    for i, density in enumerate(np.linspace(densities[0], densities[1], generated)):
        seed = first_seed + i
        out.append((f"generated-{seed}-d{density:.3f}",
                    generate_scenario(seed, GeneratorOptions(density=round(float(density), 3)))))
    return out


def route_of_world(scenario, seed: int, model) -> dict:
    """Whether a route exists in the world a drive of ``seed`` draws (riskplan.evaluation.worlds, as the drive
    does), independently of AO-RRT: a grid route (riskplan.planning.grid_route) keeping the rover disc plus
    kappa(alpha) sigma at the perception's sigma floor off the true rocks; its length at the rover's top speed is
    BARN's optimal time."""
    from riskplan import _core
    from riskplan.evaluation.worlds import draw_displacements, realized_world
    from riskplan.perception.uncertainty import SigmaRule
    from riskplan.planning.grid_route import grid_route

    world = realized_world(scenario, draw_displacements(scenario, seed))
    clearance = _core.cvar_kappa(aorrt_options().alpha) * SigmaRule().sigma_floor
    route = grid_route(world, clearance_m=clearance)
    return {"route_exists": route.found, "route_clearance_m": clearance,
            "optimal_time_s": route.length_m / model.rover.v_cmd_max if route.found else None}


def one_drive(task: dict) -> dict:
    """A drive of one planner in one world (a worker's task): its record, without the bulky arrays."""
    from dataclasses import replace

    from riskplan.driving import drive
    from riskplan.driving.peers import drive_planner
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.scenario.loader import scenario_from_dict

    model, conformal = load_model(), load_conformal()
    base = DriveOptions()
    base = replace(base, planning=replace(base.planning, unknown=task.get("unknown", base.planning.unknown)))
    planner, options = drive_planner(task["planner"], base, model, conformal)
    scenario = scenario_from_dict(task["scenario"], source=task["world"])
    t0 = time.perf_counter()
    r = drive(scenario, options, task["seed"], planner=planner, model=model, conformal=conformal)
    return {"world": task["world"], "seed": task["seed"], "planner": task["planner"], "status": r.status,
            "summary": r.summary, "wall_s": time.perf_counter() - t0, **route_of_world(scenario, task["seed"], model),
            "warm_latency_s": [c["latency"]["replan_s"] for c in r.cycles
                               if c["replanned"] and c.get("plan_info", {}).get("warm") and not c["deliberated"]],
            "cycle_s": options.cycle_s, "stages": stage_costs(r.cycles)}


def stage_costs(cycles) -> list:
    """Per replanning cycle: (measured perception + map + check s, measured planning s incl. recoveries, charged s)
    (issue #41: the clock's model against what the thinking cost)."""
    return [(c["latency"]["perceive_s"] + c["latency"]["check_s"], c["latency"]["plan_s"], c["charged_s"])
            for c in cycles if c["replanned"]]


def barn_score(record: dict) -> float:
    """The BARN challenge's metric (Daffan/the-barn-challenge): success x optimal time / clip(time, 2 optimal,
    8 optimal); 0 for a drive that did not arrive or a world without a route."""
    opt = record.get("optimal_time_s")
    if record["status"] != "reached" or not opt:
        return 0.0
    return float(opt / np.clip(record["summary"]["time_to_goal_s"], 2 * opt, 8 * opt))


def _median(values):
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else None


def _pct(n, d):
    return 100.0 * n / d if d else float("nan")


def summarise(records: list) -> dict:
    """Per planner: the measures of the module docstring, and the goals of issue #32 where they apply."""
    by = {}
    for r in records:
        by.setdefault(r["planner"], []).append(r)
    oracle = {(r["world"], r["seed"]): r for r in by.get("oracle", [])}
    out = {}
    for name, rs in by.items():
        n = len(rs)
        statuses = [r["status"] for r in rs]
        reached = [r for r in rs if r["status"] == "reached"]
        ratios_t, ratios_d = [], []
        for r in reached:
            o = oracle.get((r["world"], r["seed"]))
            if o is not None and o["status"] == "reached":
                ratios_t.append(r["summary"]["time_to_goal_s"] / o["summary"]["time_to_goal_s"])
                ratios_d.append(r["summary"]["distance_m"] / max(o["summary"]["distance_m"], 1e-9))
        where_oracle = [r for r in rs if oracle.get((r["world"], r["seed"]), {}).get("status") == "reached"]
        latencies = [v for r in rs for v in r["warm_latency_s"]]
        cycles = sum(r["summary"]["cycles"] for r in rs)
        waited = sum(r["summary"]["waited_cycles"] for r in rs)
        waited_valid = sum(r["summary"]["waited_cycles_plan_valid"] for r in rs)
        metres = sum(r["summary"]["distance_m"] for r in rs)
        flips = sum(r["summary"]["path_flips"] for r in rs)
        predicted = [p for r in rs for p in r["summary"]["predicted_collision_probability"] if p is not None]
        per_drive_max = [max(r["summary"]["predicted_collision_probability"], default=0.0) for r in rs]
        collided = statuses.count("collided")
        exists = [r for r in rs if r.get("route_exists")]
        out[name] = {
            "route_exists": len(exists),
            "reached_where_route_pct": _pct(sum(r["status"] == "reached" for r in exists), len(exists)),
            "collided_where_route_pct": _pct(sum(r["status"] == "collided" for r in exists), len(exists)),
            "timeout_where_route_pct": _pct(sum(r["status"] == "timeout" for r in exists), len(exists)),
            "barn_score": float(np.mean([barn_score(r) for r in exists])) if exists else None,
            "optimistic_plans": int(sum(r["summary"].get("optimistic_plans", 0) for r in rs)),
            "optimistic_blocked": int(sum(r["summary"].get("optimistic_blocked", 0) for r in rs)),
            "optimistic_blocked_prior": float(sum(r["summary"].get("optimistic_blocked_prior", 0.0) for r in rs)),
            "dead_ends": int(sum(bool(r["summary"].get("dead_end")) for r in rs)),
            "drives": n,
            "reached_pct": _pct(len(reached), n),
            "collided_pct": _pct(collided, n),
            "stopped_pct": _pct(sum(s.startswith("stopped") for s in statuses), n),
            "timeout_pct": _pct(statuses.count("timeout"), n),
            "collisions": collided,
            "reached_where_oracle_reached_pct": _pct(sum(r["status"] == "reached" for r in where_oracle),
                                                     len(where_oracle)),
            "time_vs_oracle_median": _median(ratios_t),
            "length_vs_oracle_median": _median(ratios_d),
            "replans_per_drive": float(np.mean([r["summary"]["replans"] for r in rs])),
            "flips_per_10m": 10.0 * flips / metres if metres > 0 else 0.0,
            "latency_p50_s": float(np.percentile(latencies, 50)) if latencies else None,
            "latency_p99_s": float(np.percentile(latencies, 99)) if latencies else None,
            "latency_p50_cycle_fraction": (float(np.percentile(latencies, 50)) / rs[0]["cycle_s"]
                                           if latencies else None),
            "waited_pct": _pct(waited, cycles),
            "waited_plan_valid_pct": _pct(waited_valid, cycles),
            "predicted_p_mean": float(np.mean(predicted)) if predicted else None,
            "predicted_p_drive_max_mean": float(np.mean(per_drive_max)) if per_drive_max else None,
            "realised_collision_rate": collided / n if n else None,
            "wall_s_median": _median([r["wall_s"] for r in rs]),
            **_clock(rs),
        }
    return out


def _clock(rs: list) -> dict:
    """The simulated clock against the machine, over every replanning cycle of these drives: medians of the
    measured perception + check and planning seconds, of the charged seconds, and of charged / measured."""
    st = np.array([x for r in rs for x in r.get("stages", [])], dtype=float).reshape(-1, 3)
    if not len(st):
        return {"perceive_measured_p50": None, "plan_measured_p50": None, "charged_p50": None,
                "charged_over_measured_p50": None}
    return {"perceive_measured_p50": float(np.median(st[:, 0])), "plan_measured_p50": float(np.median(st[:, 1])),
            "charged_p50": float(np.median(st[:, 2])),
            "charged_over_measured_p50": float(np.median(st[:, 2] / np.maximum(st[:, 0] + st[:, 1], 1e-9)))}


def _fmt(v, spec=".2f"):
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, spec)


def report(summary: dict, meta: dict) -> str:
    done = f"{meta['drives']} drives of {meta['worlds']} worlds x {meta['seeds']} seeds x {len(summary)} planners"
    if meta.get("interrupted"):
        done += f" (interrupted: the drives finished in {meta.get('worlds_done', '?')} worlds)"
    lines = [f"bench_drive: {done}, {meta['errors']} errors, commit {meta['commit']}, {meta['machine']}, "
             f"{meta['wall_s']:.0f} s",
             "", "| planner | reached % | collided % | stopped % | timeout % | time / oracle | length / oracle "
             "| replans/drive | flips/10 m | latency p50 (s) | p99 (s) | p50 / cycle | waited % (plan valid %) "
             "| mean predicted P | realised rate |",
             "| --- | " + " | ".join(["---"] * 14) + " |"]
    for name in [p for p in PEERS if p in summary]:
        s = summary[name]
        lines.append(f"| {name} | {_fmt(s['reached_pct'], '.1f')} | {_fmt(s['collided_pct'], '.1f')} | "
                     f"{_fmt(s['stopped_pct'], '.1f')} | {_fmt(s['timeout_pct'], '.1f')} | "
                     f"{_fmt(s['time_vs_oracle_median'])} | {_fmt(s['length_vs_oracle_median'])} | "
                     f"{_fmt(s['replans_per_drive'], '.1f')} | {_fmt(s['flips_per_10m'])} | "
                     f"{_fmt(s['latency_p50_s'], '.3f')} | {_fmt(s['latency_p99_s'], '.3f')} | "
                     f"{_fmt(s['latency_p50_cycle_fraction'])} | {_fmt(s['waited_pct'], '.1f')} "
                     f"({_fmt(s['waited_plan_valid_pct'], '.1f')}) | {_fmt(s['predicted_p_mean'], '.2g')} | "
                     f"{_fmt(s['realised_collision_rate'], '.3f')} |")
    lines += ["", "| planner | worlds with a route | reached there % | collided there % | timeout there % | BARN score "
              "| optimistic routes | their tails found blocked (prior's expectation) | dead ends |",
              "| --- | " + " | ".join(["---"] * 8) + " |"]
    for name in [p for p in PEERS if p in summary]:
        s = summary[name]
        lines.append(f"| {name} | {s['route_exists']} of {s['drives']} | {_fmt(s['reached_where_route_pct'], '.1f')} | "
                     f"{_fmt(s['collided_where_route_pct'], '.1f')} | {_fmt(s['timeout_where_route_pct'], '.1f')} | "
                     f"{_fmt(s['barn_score'], '.3f')} | {s['optimistic_plans']} | {s['optimistic_blocked']} "
                     f"({s['optimistic_blocked_prior']:.1f}) | {s['dead_ends']} |")
    lines += ["", "| planner | replanning cycles: perception + check measured p50 (s) | planning measured p50 (s) "
              "| charged p50 (s) | charged / measured p50 |", "| --- | --- | --- | --- | --- |"]
    for name in [p for p in PEERS if p in summary]:
        s = summary[name]
        lines.append(f"| {name} | {_fmt(s['perceive_measured_p50'], '.3f')} | {_fmt(s['plan_measured_p50'], '.3f')} "
                     f"| {_fmt(s['charged_p50'], '.3f')} | {_fmt(s['charged_over_measured_p50'])} |")
    lines += ["", "For scale: move_base + DWA on BARN's 50 held-out worlds, 88% success and 4.8% collisions (the BARN "
              "challenge's baseline)."]
    r = summary.get("riskplan")
    if r:
        peers_colliding = [p for p, s in summary.items() if p not in ("riskplan", "oracle") and s["collisions"] > 0]
        better = all(r["collisions"] < summary[p]["collisions"] and r["reached_pct"] >= summary[p]["reached_pct"]
                     for p in peers_colliding)
        goals = [
            ("riskplan collisions", "0 over all drives", f"{r['collisions']}", r["collisions"] == 0),
            ("goal reached where the oracle reaches it", ">= 95%", _fmt(r["reached_where_oracle_reached_pct"], ".1f")
             + "%", (r["reached_where_oracle_reached_pct"] or 0) >= 95),
            ("time to goal / oracle, median", "<= 1.2", _fmt(r["time_vs_oracle_median"]),
             r["time_vs_oracle_median"] is not None and r["time_vs_oracle_median"] <= 1.2),
            ("against every peer that collides", "fewer collisions, reach no lower",
             ", ".join(peers_colliding) or "no peer collides", better),
            ("replan latency p50 / p99", "<= 0.25 s / <= 0.5 s",
             f"{_fmt(r['latency_p50_s'], '.3f')} / {_fmt(r['latency_p99_s'], '.3f')} s",
             r["latency_p50_s"] is not None and r["latency_p50_s"] <= 0.25 and (r["latency_p99_s"] or 9) <= 0.5),
            ("cycles waiting where the plan was valid", "0%", _fmt(r["waited_plan_valid_pct"], ".1f") + "%",
             r["waited_plan_valid_pct"] == 0),
            ("path flips", "<= 1 per 10 m", _fmt(r["flips_per_10m"]), r["flips_per_10m"] <= 1.0),
        ]
        lines += ["", "| goal (riskplan) | target | measured | met |", "| --- | --- | --- | --- |"]
        lines += [f"| {g} | {t} | {m} | {'yes' if ok else 'NO'} |" for g, t, m, ok in goals]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generated", type=int, default=4, help="generated worlds (default 4: the run that fits)")
    ap.add_argument("--seeds", type=int, default=1, help="seeds per world (default 1)")
    ap.add_argument("--first-seed", type=int, default=201, help="the first generated world's seed (default 201)")
    ap.add_argument("--unknown", default="priced", choices=("priced", "obstacle"),
                    help="DrivePlanning.unknown for every planner (default priced, the drive's default)")
    ap.add_argument("--planners", nargs="+", default=list(PEERS), choices=PEERS)
    ap.add_argument("--executor", default="process", choices=EXECUTORS)
    ap.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=None, help="results JSON (every drive's record and the summary)")
    args = ap.parse_args()
    ws = worlds(args.generated, args.first_seed)
    tasks = [{"world": name, "scenario": doc, "seed": seed, "planner": p, "unknown": args.unknown}
             for name, doc in ws for seed in range(1, args.seeds + 1) for p in args.planners]
    t0 = time.perf_counter()
    run = run_tasks(one_drive, tasks, executor=args.executor, workers=args.workers, address=args.address,
                    desc="drives")
    records = [r for r in run.results if r is not None]
    for i, e in sorted(run.errors.items()):
        print(f"drive {tasks[i]['world']} seed {tasks[i]['seed']} {tasks[i]['planner']}: {e}", file=sys.stderr)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    meta = {"drives": len(records), "worlds": len(ws), "seeds": args.seeds, "commit": commit, "unknown": args.unknown,
            "machine": f"{platform.machine()}, {platform.processor() or 'cpu'}",
            "wall_s": time.perf_counter() - t0, "errors": len(run.errors), "interrupted": run.interrupted,
            "worlds_done": len({r["world"] for r in records}), "planned": len(tasks),
            # the run is whole when every planned drive came back and nothing interrupted it
            "complete": len(records) == len(tasks) and not run.interrupted and not run.errors}
    summary = summarise(records)
    print(report(summary, meta))
    if args.out:
        write_json_atomic(args.out, {"meta": meta, "summary": summary, "drives": records})
    return 1 if run.errors else 0


if __name__ == "__main__":
    sys.exit(main())
