"""`riskplan plan`: AO-RRT, then a refiner (SCP by default), on a scenario, with a summary
table per stage, DIR/trajectory.json and DIR/plan.png. The planner flags come from the option
tables (riskplan.cli.option_flags): their help, units, domains and defaults are the options' own."""

from __future__ import annotations

import sys

from riskplan.cli.option_flags import option_flags, overrides
from riskplan.cli.output import writable_dir
from riskplan.end_to_end import REFINERS
from riskplan.errors import RiskplanError

MAX_VALIDATION_RUNS = 1_000_000
# AO-RRT's fields with a flag of the same name, and the refinement's with an --scp- flag
AORRT_FLAGS = {"risk_weight": "--risk-weight", "alpha": "--alpha", "seed": "--seed", "time_limit": "--time-limit",
               "max_iterations": "--max-iterations"}
REFINE_FLAGS = {"objective": {"w_risk": "--scp-risk-weight", "alpha": "--scp-alpha"},
                "step": {"curvature": "--scp-curvature"}}


def register(sub) -> None:
    from riskplan import _core
    from riskplan.option_table import rows
    from riskplan.refine.options import CURVATURES, ObjectiveWeights, StepModel

    d = _core.AoRrtOptions()  # the one definition of the defaults
    p = sub.add_parser("plan", help="plan a trajectory with risk-aware AO-RRT")
    p.add_argument("scenario", help="scenario YAML file or bundled scenario name")
    flags = option_flags(p, _core.AoRrtOptions.fields(), AORRT_FLAGS)
    p.add_argument("--clearance-margin", type=float, default=None, metavar="M",
                   help="clearance (m) every planner keeps from a nominal obstacle boundary: AO-RRT's hard check "
                        f"and the SCP's d_safe (default {d.clearance_margin:g})")
    p.add_argument("--model", default=None, help="model file (default: bundled)")
    p.add_argument("--conformal", default=None, help="conformal set (default: the bundled model's)")
    p.add_argument("--refiner", default="scp", choices=REFINERS, help="refinement after AO-RRT (default scp)")
    flags += option_flags(p, rows(ObjectiveWeights), REFINE_FLAGS["objective"], prefix="refine.objective.")
    flags += option_flags(p, rows(StepModel), REFINE_FLAGS["step"], prefix="refine.step.",
                          choices={"curvature": CURVATURES})
    p.add_argument("--validate", type=int, default=0, metavar="N",
                   help="track the final plan N times on the ground-truth simulator (slip plant, obstacle boundaries "
                        "drawn from their sigma) and report the collision rate with its 95%% interval; written to "
                        "trajectory.json under 'validation' (default 0: none)")
    p.add_argument("--validate-seed", type=int, default=0, help="seed of the validation runs (default 0)")
    p.add_argument("--rare", action="store_true",
                   help="with --validate: importance-sample the runs (boundaries drawn from a proposal shifted toward "
                        "the plan, exact weights) and report the estimate, its relative standard error and a 95%% "
                        "upper bound, for probabilities too small for plain Monte Carlo (docs/validation.md)")
    from riskplan.dynamics.simulator import TERRAINS
    p.add_argument("--terrain", default="training", choices=tuple(TERRAINS),
                   help="with --validate: the ground-truth plant (training: the one the model learned from; sand, "
                        "side-slope: ones it never saw; riskplan.dynamics.simulator.TERRAINS)")
    from riskplan.planning.risk_budget import DEFAULT_RISK_BUDGET
    p.add_argument("--risk-budget", type=float, default=DEFAULT_RISK_BUDGET, metavar="P",
                   help="the largest predicted collision probability a plan may have: one above it is written for "
                        "inspection with status over_risk_budget and exit 3 (default %(default)g; "
                        "riskplan.planning.risk_budget says why)")
    p.add_argument("--chance-constraint", action="store_true",
                   help="prune AO-RRT branches whose nominal boundary risk already exceeds the risk budget")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--bag", metavar="BAG",
                   help="also write the plan as a rosbag2 (MCAP) for Foxglove / RViz / ros2 bag play: path, knot "
                        "states and commands, obstacle markers with sigma bands, the RiskMap grid (BAG.mcap or BAG: "
                        "a new folder; needs riskplan[ros]; see docs/ros.md)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(run=_plan, option_flags=flags)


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


def planner_overrides(args) -> tuple:
    """(AO-RRT overrides, refinement overrides) of the flags given. An iteration budget lifts the 1 s wall-clock
    default to 300 s, so that the iterations decide; --clearance-margin is AO-RRT's margin and the SCP's d_safe."""
    if not 0 <= args.validate <= MAX_VALIDATION_RUNS:
        raise RiskplanError(f"--validate: expected 0 to {MAX_VALIDATION_RUNS} runs, got {args.validate}")
    if args.validate_seed < 0:
        raise RiskplanError(f"--validate-seed: must be >= 0, got {args.validate_seed}")
    from riskplan.planning.risk_budget import checked_budget
    checked_budget(args.risk_budget, "--risk-budget")
    if (args.rare or args.terrain != "training") and not args.validate:
        raise RiskplanError(f"{'--rare' if args.rare else '--terrain'} applies to the validation: give --validate N")
    given = overrides(args, args.option_flags, {"refine": {"progress": not args.no_progress}})
    aorrt, refine = {k: v for k, v in given.items() if k != "refine"}, given["refine"]
    if "max_iterations" in aorrt and "time_limit" not in aorrt:   # the one iteration-budget rule (C++'s)
        from riskplan import _core
        aorrt["time_limit"] = _core.ITERATION_BUDGET_TIME_LIMIT
    if args.clearance_margin is not None:
        from riskplan import _core
        domain = next(row[2] for row in _core.AoRrtOptions.fields() if row[0] == "clearance_margin")
        problem = _core.domain_problem(domain, args.clearance_margin)
        if problem:
            raise RiskplanError(f"--clearance-margin: {problem} m")
        aorrt["clearance_margin"] = args.clearance_margin
        refine.setdefault("objective", {})["d_safe"] = args.clearance_margin
    return aorrt, refine


def _no_solution(scenario, first) -> int:
    print(summary_table({"aorrt": (first.status, first.metrics)}))
    print(f"no solution within the budget ({first.options['time_limit']:g} s, {first.stats['iterations']} "
          "iterations); try a larger --time-limit")
    unknown = len(scenario.of_kind("unknown"))
    if unknown:
        print(f"note: {unknown} obstacles are polygons of space the sensor did not see (kind 'unknown'); what it saw "
              "may hold no route. Capture again from where the rover can get to, or perceive with --no-unknown to "
              "plan through the unseen at its risk")
    return 3


def _validation(args, scenario, result, model) -> dict:
    from riskplan.dynamics.simulator import terrain
    from riskplan.evaluation import validate_plan

    v = validate_plan(scenario, result.final.dense, args.validate, args.validate_seed, model,
                      progress=not args.no_progress, rare=args.rare, terrain=terrain(args.terrain))
    v["terrain"] = args.terrain
    predicted = result.final.metrics["collision_probability"]
    where = f"{result.final_stage}, {v['runs']} runs on the ground-truth simulator ({args.terrain}), seed {v['seed']}"
    if args.rare:
        rse = v["relative_std_error"]
        print(f"validation ({where}, importance sampled): collision probability {v['estimate']:.3g} (relative "
              f"standard error {'-' if rse is None else f'{rse:.2f}'}, 95% upper bound {v['upper95']:.3g}), "
              f"RMS tracking error {v['rms_tracking_error_m']:.3f} m; predicted collision_probability {predicted:.3g}")
        return v
    print(f"validation ({where}): collision rate {v['collision_rate']:.3f} [{v['ci95'][0]:.3f}, {v['ci95'][1]:.3f}] "
          f"(95%), RMS tracking error {v['rms_tracking_error_m']:.3f} m; predicted collision_probability "
          f"{predicted:.3f}")
    return v


def _plan(args) -> int:
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.end_to_end import plan
    from riskplan.planning.trajectory_io import write_trajectory
    from riskplan.scenario import load_scenario
    from riskplan.viz.plan_plot import save_plan_figure

    aorrt, refine = planner_overrides(args)
    out = writable_dir(args.out)
    bag = None
    if args.bag:
        from riskplan.ros import bag_folder, typestore
        typestore()  # the extra is installed: fail before planning, not after
        bag = bag_folder(args.bag)
    scenario = load_scenario(args.scenario)
    model, conformal = load_model(args.model), load_conformal(args.conformal)
    result = plan(scenario, args.refiner, model, conformal, aorrt=aorrt, refine=refine, risk_budget=args.risk_budget,
                  chance_constraint=args.chance_constraint)
    if not result.has_solution:
        return _no_solution(scenario, result.stages["aorrt"])
    if result.refiner_error:
        print(f"warning: {args.refiner} refinement failed ({result.refiner_error}); keeping the AO-RRT trajectory",
              file=sys.stderr)
    print(summary_table({k: (v.status, v.metrics) for k, v in result.stages.items()}))
    doc = result.trajectory_document()
    doc["risk_budget"] = result.risk_budget
    if args.validate:
        doc["validation"] = _validation(args, scenario, result, model)
    traj = write_trajectory(out / "trajectory.json", doc)
    fig = save_plan_figure(scenario, dict(result.stages), out / "plan.png")
    status = result.status + (f" ({args.refiner} failed)" if result.refiner_error else "")
    print(f"status: {status}\nwrote {traj} and {fig}")
    if bag is not None:
        import time

        from riskplan.ros.plan_bag import write_plan_bag
        print(f"wrote {write_plan_bag(bag, scenario, doc, time.time_ns())} (rosbag2, MCAP)")
    if result.status == "over_risk_budget":
        print(f"over the risk budget: the plan's predicted collision probability "
              f"{result.final.metrics['collision_probability']:.3g} exceeds {result.risk_budget:g}; it is written "
              "for inspection, not to be driven (raise --risk-budget to accept it, or look again where the sigma is "
              "large)")
        return 3
    return 0
