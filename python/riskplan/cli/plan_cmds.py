"""`riskplan plan`: AO-RRT (and later a refiner) on a scenario, with a summary
table per stage, DIR/trajectory.json and DIR/plan.png."""

from __future__ import annotations

import sys

from riskplan.cli.output import writable_dir
from riskplan.errors import RiskplanError

REFINERS = ("scp", "ipopt", "none")


def register(sub) -> None:
    p = sub.add_parser("plan", help="plan a trajectory with risk-aware AO-RRT")
    p.add_argument("scenario", help="scenario YAML file or bundled scenario name")
    p.add_argument("--risk-weight", type=float, default=None, help="w_risk of the AO-RRT edge cost (0 = risk-neutral)")
    p.add_argument("--alpha", type=float, default=None, help="CVaR tail probability")
    p.add_argument("--seed", type=int, default=None, help="planner seed")
    p.add_argument("--time-limit", type=float, default=None, help="AO-RRT budget (s)")
    p.add_argument("--model", default=None, help="model file (default: bundled)")
    p.add_argument("--conformal", default=None, help="conformal set (default: the bundled model's)")
    p.add_argument("--refiner", default="scp", choices=REFINERS, help="refinement after AO-RRT (default scp)")
    p.add_argument("--scp-risk-weight", type=float, default=None, help="w_risk of the SCP objective")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(run=_plan)


def summary_table(stages: dict) -> str:
    head = f"{'stage':8s} {'status':12s} {'R_traj':>10s} {'effort':>8s} {'min clear (m)':>14s} {'CVaR (m s)':>10s} {'time (s)':>9s}"
    lines = [head, "-" * len(head)]
    for name, (status, m) in stages.items():
        if not m:
            lines.append(f"{name:8s} {status:12s}")
            continue
        lines.append(f"{name:8s} {status:12s} {m['joint_collision_risk']:10.4g} {m['control_cost']:8.3f} "
                     f"{m['min_clearance']:14.3f} {m.get('cvar_sum', float('nan')):10.4f} {m['plan_time_s']:9.2f}")
    return "\n".join(lines)


def _plan(args) -> int:
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.planning import plan_aorrt
    from riskplan.planning.trajectory_io import trajectory_document, write_trajectory
    from riskplan.scenario import load_scenario
    from riskplan.viz.plan_plot import save_plan_figure

    out = writable_dir(args.out)
    scenario = load_scenario(args.scenario)
    model, conformal = load_model(args.model), load_conformal(args.conformal)
    overrides = {k: v for k, v in (("risk_weight", args.risk_weight), ("alpha", args.alpha), ("seed", args.seed),
                                   ("time_limit", args.time_limit)) if v is not None}
    plan = plan_aorrt(scenario, model, conformal, **overrides)
    if not plan.has_solution:
        print(summary_table({"aorrt": (plan.status, plan.metrics)}))
        print(f"no solution within the budget ({plan.options['time_limit']:g} s, {plan.stats['iterations']} iterations); "
              "try a larger --time-limit")
        return 3
    stages = {"aorrt": plan}
    stage_docs = {"aorrt": {"status": plan.status, "metrics": plan.metrics, "options": plan.options, "stats": plan.stats}}
    final, status = plan, "aorrt_only"
    if args.refiner != "none":
        refined, note = refine(scenario, plan, model, conformal, args)
        if refined is not None:
            stages[args.refiner] = refined
            stage_docs[args.refiner] = {"status": refined.status, "metrics": refined.metrics,
                                        "options": refined.options}
            final, status = refined, f"refined_{args.refiner}"
        else:
            stage_docs[args.refiner] = {"status": "failed", "error": note, "metrics": {}}
            status = f"fallback_aorrt ({args.refiner} failed)"
            print(f"warning: {args.refiner} refinement failed ({note}); keeping the AO-RRT trajectory", file=sys.stderr)
    print(summary_table({k: (v.status, v.metrics) for k, v in stages.items()}))
    doc = trajectory_document(scenario.name, final, stage_docs, status)
    traj = write_trajectory(out / "trajectory.json", doc)
    fig = save_plan_figure(scenario, stages, out / "plan.png")
    print(f"status: {status}\nwrote {traj} and {fig}")
    return 0


def refine(scenario, plan, model, conformal, args):
    """(refined result or None, failure note). Non-convergence is a status; an exception is a failure."""
    from riskplan.refine import ScpOptions, refine_scp
    from riskplan.refine.ipopt_ref import refine_ipopt

    kw = {"progress": not args.no_progress}
    if args.scp_risk_weight is not None:
        kw["w_risk"] = args.scp_risk_weight
    if args.alpha is not None:
        kw["alpha"] = args.alpha
    try:
        options = ScpOptions(**kw)
    except ValueError as e:
        raise RiskplanError(str(e)) from None
    fn = refine_scp if args.refiner == "scp" else refine_ipopt
    try:
        result = fn(scenario, plan.states, plan.controls, plan.substeps, model, conformal, options)
    except (ArithmeticError, ValueError, RuntimeError, ImportError) as e:
        return None, f"{type(e).__name__}: {e}"
    if not scenario.is_valid(result.dense[:, 1:3]).all():
        return None, "the refined trajectory leaves the workspace or touches an obstacle"
    return result, ""
