"""Is a plan made on a perceived map as safe on the true map as one made on the true map? (issue #15)

For each scene (the bundled ones and generated maps) and seed, one **world** is drawn from the true scenario
(riskplan.evaluation.worlds: every boundary displaced by delta_i ~ N(0, sigma_i), seeded by the seed, the
displacement the Monte Carlo draws per run). A simulated stereo cloud of that world from two captures (start and
goal, 0.6 m up) is perceived into a scenario; both the perceived and the true scenario (the belief: nominal
boundaries and their sigma) are planned end to end with the same AO-RRT settings and seed, and both plans are
validated by Monte Carlo in that world: the same displacements in every run, the tracking noise drawn afresh.
The two rovers drive in the same world; one planned on what its camera saw of it, the other on the belief it
was drawn from. The goal: the perceived plan's collision rate <= 2x the true plan's, within Monte Carlo error.
The bound is 2x the true plan's rate, or the upper end of its 95% interval where that is larger: "met" when
the perceived rate is within it, "NOT met" when even the lower end of the perceived rate's interval exceeds it,
"undecided" between.

``--world nominal`` is the earlier form: the sensor sees the nominal boundaries, and the Monte Carlo draws a
fresh displacement per run. There the camera never sees the boundary the rover meets, so a perceived sigma
can only match the true one by chance: the true sigma is drawn per obstacle from the scenario's sigma mix,
independently of anything a sensor sees.

The perceived map carries the space no capture saw as obstacles (riskplan.perception.visibility). Where the
seen space holds no route, the rover looks again: up to ``--max-views`` more captures (default 4), each at the
next best view (riskplan.perception.next_view: where the route that takes unknown space as free leaves the seen
space), as riskplan.perception.explore does; the plan then starts from the start on the map of all captures.
Where even that holds no route the perceived plan is "no plan": the rover stays where it is, which collides
with nothing, and is counted on its own line rather than as met. Where the planned route skims unknown space,
the rover looks again on it, before the skim, within the same budget of views
(riskplan.perception.next_view.route_view; ``--no-route-views`` leaves that out). ``--max-views 0`` keeps the two captures
(the behaviour before the next best view). ``--no-unknown`` plans on the detected
obstacles alone (the behaviour before unknown space), for comparison; ``--drift-per-m 0`` leaves out the
localisation drift term of every sigma (the behaviour before it). Each perceived plan's own predicted collision
probability (on the perceived map) is printed next to its Monte Carlo rate: whether the number a
user sees on a perceived map errs on the safe side (in a drawn world a rate of 0 is common, so this says less
there than with ``--world nominal``).

    .venv/bin/python benchmarks/bench_perceived_plans.py --out benchmarks/results_perceived_plans.json \
        | tee benchmarks/results_perceived_plans.txt
    .venv/bin/python benchmarks/bench_perceived_plans.py --world nominal \
        --out benchmarks/results_perceived_plans_nominal.json | tee benchmarks/results_perceived_plans_nominal.txt
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from dataclasses import replace
from pathlib import Path

import jax
import numpy as np

import riskplan
from riskplan.evaluation import draw_displacements, realized_world, validate_plan
from riskplan.perception.explore import explore
from riskplan.perception.next_view import NextViewOptions
from riskplan.perception.pipeline import PerceptionOptions, perceive, to_scenario_dict
from riskplan.perception.visibility import UnknownSpaceOptions
from riskplan.perception.uncertainty import SigmaRule
from riskplan.perception.simulate import StereoSensor, simulate_cloud
from riskplan.scenario import scenario_from_dict
from riskplan.scenario.generate import generate_scenario

SETTINGS = {"risk_weight": 50.0, "alpha": 0.01, "max_iterations": 12000, "time_limit": 300.0}


BUNDLED = ("paper", "corridor", "boulders")


def scenes(bundled, generated):
    for name in bundled:
        yield name, riskplan.load_scenario(name)
    for s in generated:
        yield f"generated-{s}", scenario_from_dict(generate_scenario(s), source=f"generated-{s}")


def plan_on(scenario, seed):
    return riskplan.plan(scenario, aorrt=dict(SETTINGS, seed=seed), refine={"progress": False})


def validate(r, truth, seed, runs, displacement=None):
    """Plan result ``r`` validated on ``truth``: in one world (``displacement`` (n,) m) or over its belief."""
    if not r.has_solution:
        return {"status": r.status}
    record = validate_plan(truth, r.final.dense, runs, seed, displacement=displacement)
    return {"status": r.status, "collision_rate": record["collision_rate"], "ci95": record["ci95"],
            "predicted_on_plan_map": r.final.metrics["collision_probability"],
            "min_true_clearance": float(np.min(truth.sdf(r.final.dense[:, 1:3], per_obstacle=True)
                                               - (0.0 if displacement is None else displacement)))}


class RoutePlanner:
    """explore's ``route``: the benchmark's plan on a perceived scenario, kept so the last one is not planned
    twice."""

    def __init__(self, seed):
        self.seed, self.plans = seed, {}

    def result(self, scenario):
        key = json.dumps(scenario.to_dict(), sort_keys=True)
        if key not in self.plans:
            self.plans[key] = plan_on(scenario, self.seed)
        return self.plans[key]

    def __call__(self, scenario):
        r = self.result(scenario)
        return r.final.dense[:, 1:3] if r.has_solution else None


def perceived_map(name, truth, options, no_unknown, max_views, view_options, route=None):
    """The perceived scenario (file format) of the world ``truth`` (the one the sensor sees) from captures at its
    start and goal, 0.6 m up, and up to max_views more at the next best view: (perception, scenario dict, views
    added, origins (k, 3) m, unknown regions)."""
    s, g = truth.start, truth.goal
    origins = np.array([[s[0], s[1], 0.6], [g[0], g[1], 0.6]])
    if no_unknown:
        seen = perceive(simulate_cloud(truth, seed=1, origins=origins), origins, options)
        doc = to_scenario_dict(seen, f"{name}-perceived", s, g, robot_radius=truth.robot_radius,
                               workspace=list(truth.workspace), goal_tolerance=truth.goal_tolerance_position,
                               unknown=())
        return seen, doc, 0, origins, ()
    k = itertools.count(1)   # capture k with seed k: the first two as simulate_cloud(origins=...) gives them
    ex = explore(lambda o: simulate_cloud(truth, replace(StereoSensor(), origin=tuple(map(float, o))), seed=next(k)),
                 origins, f"{name}-perceived", s, g, robot_radius=truth.robot_radius, workspace=truth.workspace,
                 goal_tolerance=truth.goal_tolerance_position, max_views=max_views, options=options,
                 view_options=view_options, route=route)
    return ex.perception, ex.scenario, ex.views_taken, ex.origins, ex.unknown


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=list(BUNDLED), choices=BUNDLED,
                    help="bundled scenes (default: all three; none: generated maps only)")
    ap.add_argument("--generated", type=int, nargs="*", default=[41, 42, 43])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--mc-runs", type=int, default=1000)
    ap.add_argument("--no-unknown", action="store_true", help="perceived maps without unknown space")
    ap.add_argument("--drift-per-m", type=float, default=SigmaRule().drift_per_m,
                    help="localisation drift per metre from the start added to every sigma (0: none)")
    ap.add_argument("--max-views", type=int, default=4,
                    help="captures added at the next best view while the seen space holds no route (0: none)")
    ap.add_argument("--no-route-views", action="store_true",
                    help="do not look again where the planned route skims unknown space (the behaviour before)")
    ap.add_argument("--settle", action="store_true",
                    help="keep looking while the route through unknown space is shorter than the seen one")
    ap.add_argument("--world", choices=("realized", "nominal"), default="realized",
                    help="realized: the sensor sees one drawn world per seed, the rover drives in it (default); "
                         "nominal: the sensor sees the nominal boundaries, the Monte Carlo draws them per run")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    realized = args.world == "realized"
    options = PerceptionOptions(unknown=UnknownSpaceOptions(enabled=not args.no_unknown),
                                sigma_rule=SigmaRule(drift_per_m=args.drift_per_m))
    t0 = time.perf_counter()
    rows = []
    print(f"settings {SETTINGS}, seeds 1-{args.seeds}, {args.mc_runs} Monte Carlo runs on the true map per plan, "
          + ("in one world drawn per seed (the sensor sees it); " if realized else
             "boundaries drawn per run (the sensor sees the nominal ones); ") +
          f"unknown space {'off' if args.no_unknown else 'on'}; drift {args.drift_per_m:g} per m from the start; "
          f"up to {0 if args.no_unknown else args.max_views} more views"
          + ("" if args.no_unknown or args.no_route_views else ", also where the planned route skims unknown space"))
    print(f"{'scene':14s} {'seed':>4s} {'obst true/seen':>14s} {'views':>5s} {'unknown':>12s} {'true plan MC (belief)':>21s} "
          f"{'perceived plan MC':>18s} {'predicted':>9s} {'clear (m)':>9s}  verdict")
    for name, truth in scenes(args.scenes, args.generated):
        for seed in range(1, args.seeds + 1):
            # every case compiles its own refinement and Monte Carlo shapes: dropped after each, so a long run stays
            # under the kernel's limit of memory mappings (the LLVM JIT maps each executable; a run of all 18
            # cases in one process ended in "Cannot allocate memory" after 9)
            jax.clear_caches()
            planner = RoutePlanner(seed)
            route_views = not (args.no_route_views or args.no_unknown)
            if seed == 1 or realized or route_views:   # the views depend on the world, and on the planned route
                delta = draw_displacements(truth, seed) if realized else None
                world = realized_world(truth, delta) if realized else truth
                try:
                    seen, doc, views, origins, unknown = perceived_map(name, world, options, args.no_unknown,
                                                                         args.max_views,
                                                                         NextViewOptions(settle=args.settle),
                                                                         planner if route_views else None)
                    perceived = scenario_from_dict(doc, source=f"{name} perceived")
                except riskplan.RiskplanError as e:  # e.g. a perceived footprint over the start
                    print(f"{name:14s} {seed:4d} perceived map unusable: {e}")
                    perceived, error = None, str(e)
                else:
                    unknown_m2 = sum(u.unknown_m2 for u in unknown)
            if perceived is None:
                rows.append({"scene": name, "seed": seed, "error": error, "verdict": "n/a"})
                continue
            true_plan = plan_on(truth, seed)
            a = validate(true_plan, truth, seed, args.mc_runs, delta)
            if realized and "collision_rate" in a:   # the same plan over the belief, for reference
                a["belief_collision_rate"] = validate(true_plan, truth, seed, args.mc_runs)["collision_rate"]
            b = validate(planner.result(perceived), truth, seed, args.mc_runs, delta)
            verdict = "n/a"
            if "collision_rate" in a and b["status"] == "no_solution":
                verdict = "no plan"
            if "collision_rate" in a and "collision_rate" in b:
                bound = max(2 * a["collision_rate"], a["ci95"][1])  # 2x, or the true plan's MC error
                verdict = "met" if b["ci95"][0] <= bound and b["collision_rate"] <= bound else \
                    ("NOT met" if b["ci95"][0] > bound else "undecided")
            rows.append({"scene": name, "seed": seed, "world_displacement_m": None if delta is None else
                         np.round(delta, 4).tolist(), "obstacles_true": len(truth.obstacles),
                         "obstacles_seen": len(seen.obstacles), "views_added": views,
                         "origins": np.round(origins, 3).tolist(), "unknown_regions": len(unknown),
                         "unknown_m2": round(unknown_m2, 3), "true_plan": a, "perceived_plan": b, "verdict": verdict})
            fa = f"{a['collision_rate']:.3f}" if "collision_rate" in a else a["status"]
            if "belief_collision_rate" in a:
                fa += f" ({a['belief_collision_rate']:.3f})"
            fb = (f"{b['collision_rate']:.3f} [{b['ci95'][0]:.3f},{b['ci95'][1]:.3f}]" if "collision_rate" in b
                  else b["status"])
            fp = f"{b['predicted_on_plan_map']:.3f}" if "collision_rate" in b else ""
            clear = f"{b['min_true_clearance']:9.3f}" if "min_true_clearance" in b else " " * 9
            fu = f"{len(unknown)}/{unknown_m2:.1f}m2"
            print(f"{name:14s} {seed:4d} {len(truth.obstacles):7d}/{len(seen.obstacles):<6d} {views:5d} {fu:>12s} "
                  f"{fa:>21s} {fb:>18s} "
                  f"{fp:>9s} {clear}  {verdict}", flush=True)
    count = {v: sum(r["verdict"] == v for r in rows) for v in ("met", "no plan", "undecided", "NOT met", "n/a")}
    print(f"perceived plan within 2x the true plan's collision rate (within MC error): {count['met']} of {len(rows)}; "
          f"no plan (the seen space has no route; the rover stays): {count['no plan']}; undecided {count['undecided']}; "
          f"NOT met {count['NOT met']}; n/a {count['n/a']}; {time.perf_counter() - t0:.0f} s")
    planned = [r["perceived_plan"] for r in rows if "collision_rate" in r.get("perceived_plan", {})]
    covered = sum(b["predicted_on_plan_map"] >= b["ci95"][0] for b in planned)
    worst = max((b["collision_rate"] for b in planned), default=float("nan"))
    print(f"perceived plans whose own predicted collision probability (metrics.collision_probability on the perceived "
          f"map) is at least their Monte Carlo rate on the true map (its 95% lower bound): {covered} of {len(planned)}; "
          f"highest Monte Carlo rate of a perceived plan {worst:.3f}")
    if args.out:
        args.out.write_text(json.dumps({"settings": SETTINGS, "world": args.world, "unknown_space": not args.no_unknown,
                                        "route_views": not (args.no_route_views or args.no_unknown),
                                        "drift_per_m": args.drift_per_m, "max_views": args.max_views, "rows": rows},
                                       indent=1) + "\n")


if __name__ == "__main__":
    main()
