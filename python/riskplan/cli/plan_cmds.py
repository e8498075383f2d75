"""`riskplan plan`: AO-RRT (and later a refiner) on a scenario, with a summary
table per stage, DIR/trajectory.json and DIR/plan.png."""

from __future__ import annotations

import os
from pathlib import Path

from riskplan.errors import RiskplanError

REFINERS = ("none",)


def register(sub) -> None:
    p = sub.add_parser("plan", help="plan a trajectory with risk-aware AO-RRT")
    p.add_argument("scenario", help="scenario YAML file or bundled scenario name")
    p.add_argument("--risk-weight", type=float, default=None, help="w_risk of the AO-RRT edge cost (0 = risk-neutral)")
    p.add_argument("--alpha", type=float, default=None, help="CVaR tail probability")
    p.add_argument("--seed", type=int, default=None, help="planner seed")
    p.add_argument("--time-limit", type=float, default=None, help="AO-RRT budget (s)")
    p.add_argument("--model", default=None, help="model file (default: bundled)")
    p.add_argument("--conformal", default=None, help="conformal set (default: the bundled model's)")
    p.add_argument("--refiner", default="none", choices=REFINERS, help="refinement after AO-RRT")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.set_defaults(run=_plan)


def _out_dir(path) -> Path:
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RiskplanError(f"--out {out}: cannot create folder: {e.strerror}") from None
    if not os.access(out, os.W_OK):
        raise RiskplanError(f"--out {out}: folder is not writable")
    return out


def summary_table(stages: dict) -> str:
    head = f"{'stage':8s} {'status':12s} {'R_traj':>10s} {'effort':>8s} {'min clear (m)':>14s} {'CVaR sum':>9s} {'time (s)':>9s}"
    lines = [head, "-" * len(head)]
    for name, (status, m) in stages.items():
        if not m:
            lines.append(f"{name:8s} {status:12s}")
            continue
        lines.append(f"{name:8s} {status:12s} {m['joint_collision_risk']:10.4g} {m['control_cost']:8.3f} "
                     f"{m['min_clearance']:14.3f} {m.get('cvar_sum', float('nan')):9.4f} {m['plan_time_s']:9.2f}")
    return "\n".join(lines)


def _plan(args) -> int:
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.planning import plan_aorrt
    from riskplan.planning.trajectory_io import trajectory_document, write_trajectory
    from riskplan.scenario import load_scenario
    from riskplan.viz.plan_plot import save_plan_figure

    out = _out_dir(args.out)
    scenario = load_scenario(args.scenario)
    model, conformal = load_model(args.model), load_conformal(args.conformal)
    overrides = {k: v for k, v in (("risk_weight", args.risk_weight), ("alpha", args.alpha), ("seed", args.seed),
                                   ("time_limit", args.time_limit)) if v is not None}
    plan = plan_aorrt(scenario, model, conformal, **overrides)
    stages = {"aorrt": (plan.status, plan.metrics)}
    print(summary_table(stages))
    if not plan.has_solution:
        print(f"no solution within the budget ({plan.options['time_limit']:g} s, {plan.stats['iterations']} iterations); "
              "try a larger --time-limit")
        return 3
    doc = trajectory_document(scenario.name, plan, {"aorrt": {"status": plan.status, "metrics": plan.metrics,
                                                              "options": plan.options, "stats": plan.stats}},
                              plan.status)
    traj = write_trajectory(out / "trajectory.json", doc)
    fig = save_plan_figure(scenario, {"aorrt": plan}, out / "plan.png")
    print(f"wrote {traj} and {fig}")
    return 0
