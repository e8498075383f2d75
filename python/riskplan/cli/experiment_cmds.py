"""`riskplan experiment` (the paper's experiment) and `riskplan sweep` (the
risk–cost trade-off), both in parallel on local processes or on Ray.

Ctrl-C stops the workers; what finished is written out and the command
exits with 130."""

from __future__ import annotations

import sys

from riskplan.cli.output import writable_dir
from riskplan.errors import RiskplanError
from riskplan.end_to_end import REFINERS
from riskplan.experiments.executors import EXECUTORS
from riskplan.experiments.experiment import ExperimentConfig
from riskplan.experiments.settings import AORRT_BUDGET, RISK_AWARE, RISK_NEUTRAL
from riskplan.experiments.sweep import SweepConfig

_EXPERIMENT, _SWEEP = ExperimentConfig(), SweepConfig()


def _executor_args(p):
    p.add_argument("--executor", default="process", choices=EXECUTORS,
                   help="where cases run: local processes (default), a Ray cluster, or serially in this process")
    p.add_argument("--workers", type=int, default=None, help="parallel workers (default: the CPU count, at most 8)")
    p.add_argument("--address", default=None,
                   help="Ray cluster to join ('auto' or 'ray://host:10001'); default: start a local one. Join only "
                        "clusters you trust: Ray unpickles what the workers return, which can run code")
    p.add_argument("--mc-runs", type=int, default=_EXPERIMENT.mc_runs,
                   help=f"Monte Carlo runs per plan (0 = none; default {_EXPERIMENT.mc_runs})")
    p.add_argument("--max-iterations", type=int, default=AORRT_BUDGET["max_iterations"],
                   help=f"AO-RRT iteration budget per plan (default {AORRT_BUDGET['max_iterations']}; "
                        "machine-independent)")
    p.add_argument("--scp-iterations", type=int, default=None, help="SCP iteration limit (default: RefineOptions.stop.max_iterations)")
    p.add_argument("--model", default=None, help="model file (default: bundled)")
    p.add_argument("--conformal", default=None, help="conformal set (default: the bundled model's)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _seeds(n: int):
    if n < 1:
        raise RiskplanError(f"--seeds: need at least 1, got {n}")
    return tuple(range(1, n + 1))


def register(sub) -> None:
    p = sub.add_parser("experiment", help="the paper's experiment: risk-neutral vs risk-aware, before/after SCP")
    p.add_argument("scenario", nargs="?", default="paper", help="scenario YAML or bundled name (default: paper)")
    p.add_argument("--resume", action="store_true",
                   help="take the cases already finished in OUT/checkpoints (same scenario, options and seed) "
                        "from there and plan only the rest")
    p.add_argument("--seeds", type=int, default=len(_EXPERIMENT.seeds),
                   help=f"seeds 1..N (default {len(_EXPERIMENT.seeds)})")
    p.add_argument("--risk-weight", type=float, default=RISK_AWARE["risk_weight"],
                   help=f"w_risk of the risk-aware planner (default {RISK_AWARE['risk_weight']:g})")
    p.add_argument("--alpha", type=float, default=RISK_AWARE["alpha"],
                   help=f"CVaR alpha of the risk-aware planner (default {RISK_AWARE['alpha']:g})")
    _executor_args(p)
    p.set_defaults(run=_experiment)

    s = sub.add_parser("sweep", help="Pareto curve of control cost against risk over AO-RRT risk weights")
    s.add_argument("scenario", help="scenario YAML or bundled name")
    s.add_argument("--risk-weights", type=float, nargs="+", default=list(_SWEEP.risk_weights),
                   help="AO-RRT w_risk values (default " + " ".join(f"{w:g}" for w in _SWEEP.risk_weights) + ")")
    s.add_argument("--seeds", type=int, default=len(_SWEEP.seeds),
                   help=f"seeds 1..N per weight (default {len(_SWEEP.seeds)})")
    s.add_argument("--alpha", type=float, default=_SWEEP.alpha, help=f"CVaR alpha of AO-RRT (default {_SWEEP.alpha:g})")
    s.add_argument("--refiner", default="scp", choices=REFINERS, help="refiner (default scp)")
    _executor_args(s)
    s.set_defaults(run=_sweep)

    r = sub.add_parser("reliability",
                       help="predicted risk (R_traj, collision_probability) against Monte Carlo collision rates over "
                            "experiment and sweep results")
    r.add_argument("results", nargs="+", help="results.json of `riskplan experiment`, sweep.json of `riskplan sweep`")
    r.add_argument("--out", required=True, help="output folder: reliability.json, reliability.md, reliability.png")
    r.set_defaults(run=_reliability)


def _common(args) -> dict:
    if args.mc_runs < 0:
        raise RiskplanError(f"--mc-runs: must be >= 0, got {args.mc_runs}")
    if args.max_iterations < 1:
        raise RiskplanError(f"--max-iterations: must be >= 1, got {args.max_iterations}")
    refine = {} if args.scp_iterations is None else {"stop": {"max_iterations": args.scp_iterations}}
    if args.scp_iterations is not None and args.scp_iterations < 1:
        raise RiskplanError(f"--scp-iterations: must be >= 1, got {args.scp_iterations}")
    if args.address is not None and args.executor != "ray":
        raise RiskplanError("--address needs --executor ray")
    return dict(aorrt={**AORRT_BUDGET, "max_iterations": args.max_iterations}, refine=refine, mc_runs=args.mc_runs,
                model=args.model, conformal=args.conformal)


def _experiment(args) -> int:
    from riskplan.experiments import PlannerSetup, run_experiment

    out = writable_dir(args.out)
    if not args.risk_weight >= 0 or not 0 < args.alpha <= 1:
        raise RiskplanError("--risk-weight must be >= 0 and --alpha in (0, 1]")
    config = ExperimentConfig(scenario=args.scenario, seeds=_seeds(args.seeds),
                              planners=(PlannerSetup("risk-neutral", RISK_NEUTRAL),
                                        PlannerSetup("risk-aware", {"risk_weight": args.risk_weight,
                                                                    "alpha": args.alpha})),
                              **_common(args))
    result = run_experiment(config, out, args.executor, args.workers, args.address, progress=not args.no_progress,
                            resume=args.resume)
    from riskplan.scenario import load_scenario
    from riskplan.viz.experiment_plot import save_experiment_figures
    result.files.update(save_experiment_figures(load_scenario(config.scenario), result, out))
    print(result.files["table"].read_text())
    print("wrote " + ", ".join(str(f) for f in result.files.values()))
    if result.interrupted:
        print("interrupted: the table holds the cases finished before Ctrl-C", file=sys.stderr)
        return 130
    return 1 if result.errors else 0


def _sweep(args) -> int:
    from riskplan.experiments import run_sweep

    out = writable_dir(args.out)
    if not 0 < args.alpha <= 1:
        raise RiskplanError(f"--alpha: must be in (0, 1], got {args.alpha}")
    config = SweepConfig(scenario=args.scenario, risk_weights=tuple(args.risk_weights), seeds=_seeds(args.seeds),
                         alpha=args.alpha, refiner=args.refiner, **_common(args))
    result = run_sweep(config, out, args.executor, args.workers, args.address, progress=not args.no_progress)
    from riskplan.scenario import load_scenario
    from riskplan.viz.experiment_plot import save_sweep_figure
    result.files.update(save_sweep_figure(load_scenario(config.scenario).name, result, config.alpha, out / "pareto.png"))
    print(result.files["table"].read_text())
    print("wrote " + ", ".join(str(f) for f in result.files.values()))
    if result.interrupted:
        print(f"interrupted: kept {len(result.points)} finished plans", file=sys.stderr)
        return 130
    return 1 if result.errors else 0


def _reliability(args) -> int:
    from riskplan.evaluation.reliability import reliability_markdown, reliability_points, reliability_summary
    from riskplan.files import dumps_json, write_text_atomic
    from riskplan.viz.reliability_plot import save_reliability_figure

    out = writable_dir(args.out)
    points = reliability_points(args.results)
    summary = reliability_summary(points)
    doc = {"format": "riskplan.reliability/1", "sources": list(args.results), "summary": summary,
           "points": [vars(p) for p in points]}
    files = [write_text_atomic(out / "reliability.json", dumps_json(doc) + "\n"),
             write_text_atomic(out / "reliability.md", reliability_markdown(summary, list(args.results))),
             save_reliability_figure(points, summary, out / "reliability.png")]
    print(files[1].read_text())
    print("wrote " + ", ".join(str(f) for f in files))
    return 0
