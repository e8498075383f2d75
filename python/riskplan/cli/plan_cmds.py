"""`riskplan plan`: AO-RRT, then a refiner (SCP by default), on a scenario, with a summary
table per stage, DIR/trajectory.json and DIR/plan.png."""

from __future__ import annotations

import re
import sys

from riskplan.cli.output import writable_dir

from riskplan.end_to_end import REFINERS
from riskplan.errors import RiskplanError
from riskplan.refine.options import CURVATURES

MAX_VALIDATION_RUNS = 1_000_000


def validate(scenario, stage, model, runs: int, seed: int, progress: bool = False) -> dict:
    """Monte Carlo validation of a plan stage on the ground-truth simulator (riskplan.evaluation.monte_carlo):
    {runs, collisions, collision_rate, ci95 (Wilson), rms_tracking_error_m, seed}."""
    from riskplan.evaluation import monte_carlo

    mc = monte_carlo(scenario, stage.dense, runs=runs, seed=seed, model=model, progress=progress)
    return {"runs": mc.runs, "collisions": mc.collisions, "collision_rate": mc.collision_rate,
            "ci95": list(mc.ci95), "rms_tracking_error_m": mc.rms_tracking_error_m, "seed": seed}


def register(sub) -> None:
    from riskplan import _core

    d = _core.AoRrtOptions()  # the one definition of the defaults
    p = sub.add_parser("plan", help="plan a trajectory with risk-aware AO-RRT")
    p.add_argument("scenario", help="scenario YAML file or bundled scenario name")
    p.add_argument("--risk-weight", type=float, default=None,
                   help=f"w_risk of the AO-RRT edge cost, 1/(m s) (default {d.risk_weight:g}, measured on 43 maps: "
                        f"docs/aorrt.md; 0 = risk-neutral)")
    p.add_argument("--alpha", type=float, default=None,
                   help=f"AO-RRT's CVaR tail probability (edge CVaR over M and RiskSDF's kappa(alpha) margin; "
                        f"default {d.alpha:g})")
    p.add_argument("--seed", type=int, default=None, help="planner seed")
    p.add_argument("--time-limit", type=float, default=None, help="AO-RRT budget (s)")
    p.add_argument("--max-iterations", type=int, default=None,
                   help="AO-RRT iteration budget: the same plan on any machine (the time limit becomes 300 s "
                        "unless given)")
    p.add_argument("--clearance-margin", type=float, default=None, metavar="M",
                   help="clearance (m) every planner keeps from a nominal obstacle boundary: AO-RRT's hard check "
                        f"and the SCP's d_safe (default {d.clearance_margin:g})")
    p.add_argument("--model", default=None, help="model file (default: bundled)")
    p.add_argument("--conformal", default=None, help="conformal set (default: the bundled model's)")
    p.add_argument("--refiner", default="scp", choices=REFINERS, help="refinement after AO-RRT (default scp)")
    p.add_argument("--scp-risk-weight", type=float, default=None, help="w_risk of the SCP objective")
    p.add_argument("--scp-alpha", type=float, default=None, help="CVaR tail probability of the SCP objective")
    p.add_argument("--scp-curvature", default=None, choices=CURVATURES,
                   help="SCP step: 'none' is the paper's subproblem (default); 'bfgs' adds an exact-then-quasi-Newton "
                        "curvature term (docs/scp.md)")
    p.add_argument("--validate", type=int, default=0, metavar="N",
                   help="track the final plan N times on the ground-truth simulator (slip plant, obstacle boundaries "
                        "drawn from their sigma) and report the collision rate with its 95%% interval; written to "
                        "trajectory.json under 'validation' (default 0: none)")
    p.add_argument("--validate-seed", type=int, default=0, help="seed of the validation runs (default 0)")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--bag", metavar="BAG",
                   help="also write the plan as a rosbag2 (MCAP) for Foxglove / RViz / ros2 bag play: path, knot "
                        "states and commands, obstacle markers with sigma bands, the RiskMap grid (BAG.mcap or BAG: "
                        "a new folder; needs riskplan[ros]; see docs/ros.md)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(run=_plan)


def summary_table(stages: dict) -> str:
    head = (f"{'stage':8s} {'status':12s} {'R_traj':>10s} {'P(collide)':>10s} {'effort':>8s} {'min clear (m)':>14s} "
            f"{'CVaR (m s)':>10s} {'time (s)':>9s}")
    lines = [head, "-" * len(head)]
    for name, (status, m) in stages.items():
        if not m:
            lines.append(f"{name:8s} {status:12s}")
            continue
        lines.append(f"{name:8s} {status:12s} {m['joint_collision_risk']:10.4g} "
                     f"{m.get('collision_probability', float('nan')):10.4g} {m['control_cost']:8.3f} "
                     f"{m['min_clearance']:14.3f} {m.get('cvar_sum', float('nan')):10.4f} {m['plan_time_s']:9.2f}")
    return "\n".join(lines)


def _plan(args) -> int:
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.end_to_end import plan
    from riskplan.planning.trajectory_io import write_trajectory
    from riskplan.scenario import load_scenario
    from riskplan.viz.plan_plot import save_plan_figure

    if not 0 <= args.validate <= MAX_VALIDATION_RUNS:
        raise RiskplanError(f"--validate: expected 0 to {MAX_VALIDATION_RUNS} runs, got {args.validate}")
    if args.validate_seed < 0:
        raise RiskplanError(f"--validate-seed: must be >= 0, got {args.validate_seed}")
    if args.clearance_margin is not None and not 0.0 <= args.clearance_margin <= 10.0:
        raise RiskplanError(f"--clearance-margin: expected 0 to 10 m, got {args.clearance_margin}")
    out = writable_dir(args.out)
    bag = None
    if args.bag:
        from riskplan.ros import bag_folder, typestore
        typestore()  # the extra is installed: fail before planning, not after
        bag = bag_folder(args.bag)
    scenario = load_scenario(args.scenario)
    model, conformal = load_model(args.model), load_conformal(args.conformal)
    time_limit = args.time_limit
    if args.max_iterations is not None and time_limit is None:
        time_limit = 300.0
    aorrt = {k: v for k, v in (("risk_weight", args.risk_weight), ("alpha", args.alpha), ("seed", args.seed),
                               ("time_limit", time_limit), ("max_iterations", args.max_iterations),
                               ("clearance_margin", args.clearance_margin)) if v is not None}
    scp = {"progress": not args.no_progress}
    if args.clearance_margin is not None:
        scp["d_safe"] = args.clearance_margin
    if args.scp_risk_weight is not None:
        scp["w_risk"] = args.scp_risk_weight
    if args.scp_alpha is not None:
        scp["alpha"] = args.scp_alpha
    if args.scp_curvature is not None:
        scp["curvature"] = args.scp_curvature
    result = plan(scenario, args.refiner, model, conformal, aorrt=aorrt, scp=scp)
    first = result.stages["aorrt"]
    if not result.has_solution:
        print(summary_table({"aorrt": (first.status, first.metrics)}))
        print(f"no solution within the budget ({first.options['time_limit']:g} s, {first.stats['iterations']} "
              "iterations); try a larger --time-limit")
        unknown = re.search(r"obstacles\[(\d+):\] are (\d+) polygons of unknown space", scenario.description)
        if unknown:
            print(f"note: obstacles[{unknown.group(1)}:] are {unknown.group(2)} polygons of space the sensor did not "
                  "see; what it saw may hold no route. Capture again from where the rover can get to, or perceive "
                  "with --no-unknown to plan through the unseen at its risk")
        return 3
    if result.refiner_error:
        print(f"warning: {args.refiner} refinement failed ({result.refiner_error}); keeping the AO-RRT trajectory",
              file=sys.stderr)
    print(summary_table({k: (v.status, v.metrics) for k, v in result.stages.items()}))
    status = result.status + (f" ({args.refiner} failed)" if result.refiner_error else "")
    doc = result.trajectory_document()
    if args.validate:
        doc["validation"] = validate(scenario, result.final, model, args.validate, args.validate_seed,
                                     progress=not args.no_progress)
        v = doc["validation"]
        print(f"validation ({result.final_stage}, {v['runs']} runs on the ground-truth simulator, seed {v['seed']}): "
              f"collision rate {v['collision_rate']:.3f} [{v['ci95'][0]:.3f}, {v['ci95'][1]:.3f}] (95%), "
              f"RMS tracking error {v['rms_tracking_error_m']:.3f} m; predicted collision_probability "
              f"{result.final.metrics['collision_probability']:.3f}")
    traj = write_trajectory(out / "trajectory.json", doc)
    fig = save_plan_figure(scenario, dict(result.stages), out / "plan.png")
    print(f"status: {status}\nwrote {traj} and {fig}")
    if bag is not None:
        import time

        from riskplan.ros.plan_bag import write_plan_bag
        print(f"wrote {write_plan_bag(bag, scenario, doc, time.time_ns())} (rosbag2, MCAP)")
    return 0
