"""`riskplan data simulate`, `riskplan model train|calibrate|build-default|show`."""

from __future__ import annotations

from riskplan.cli.output import writable_file
from riskplan.errors import RiskplanError


def register(sub) -> None:
    data = sub.add_parser("data", help="rover logs").add_subparsers(dest="data_command", required=True)
    p = data.add_parser("simulate", help="simulate ground-truth rover logs on granular terrain (CSV)")
    p.add_argument("--out", required=True, help="CSV file to write (columns t,x,y,theta,v_x,omega,v_cmd,omega_cmd)")
    p.add_argument("--duration", type=float, default=600.0, help="seconds of driving; default 600")
    p.add_argument("--seed", type=int, default=0, help="random seed; default 0")
    p.set_defaults(run=_simulate)

    model = sub.add_parser("model", help="the learned residual and its conformal set").add_subparsers(
        dest="model_command", required=True)
    p = model.add_parser("train", help="train the residual network Phi(v)u on a log")
    p.add_argument("log", help="CSV log")
    p.add_argument("--out", required=True, help="model file to write (JSON)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-steps", type=int, default=3000)
    p.add_argument("--hidden", type=int, nargs="+", default=[16, 16], help="hidden layer widths; default 16 16")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(run=_train)

    p = model.add_parser("calibrate", help="split-conformal disturbance set M on data disjoint from training")
    p.add_argument("log", help="CSV log (the training log's hold-out is used if it is the same file)")
    p.add_argument("--model", required=True, help="model file")
    p.add_argument("--out", required=True, help="conformal set to write (JSON)")
    p.add_argument("--confidence", type=float, default=0.95)
    p.add_argument("--resolution", type=int, nargs=2, default=[3, 3], metavar=("N_L", "N_E"),
                   help="grid points per axis; default 3 3 (M = 9)")
    p.add_argument("--seed", type=int, default=1, help="seed of the calibration/test split")
    p.add_argument("--sustained-window", type=float, default=None, metavar="S",
                   help="window (s) of the sustained set, the error means the tracking spread is taken from; "
                        "default 1.0 (docs/validation.md)")
    p.set_defaults(run=_calibrate)

    p = model.add_parser("build-default", help="rebuild the bundled model and conformal set from fixed seeds")
    p.add_argument("--out-dir", required=True)
    p.add_argument("--duration", type=float, default=600.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-steps", type=int, default=3000)
    p.set_defaults(run=_build_default)

    p = model.add_parser("show", help="summarise a model file and its conformal set")
    p.add_argument("--model", default=None, help="model file (default: bundled)")
    p.add_argument("--conformal", default=None, help="conformal set (default: bundled)")
    p.set_defaults(run=_show)


def _simulate(args) -> int:
    from riskplan.dynamics.workflow import simulate_to_csv

    if not args.duration > 0:
        raise RiskplanError(f"--duration must be > 0, got {args.duration}")
    out = simulate_to_csv(writable_file(args.out), args.duration, args.seed)
    print(f"wrote {out} ({int(args.duration * 100)} rows at 100 Hz)")
    return 0


def _train(args) -> int:
    from riskplan.dynamics.workflow import summary_lines, train_from_csv
    from riskplan.dynamics.training import TrainOptions

    out = writable_file(args.out)
    opts = TrainOptions(hidden=tuple(args.hidden), max_steps=args.max_steps, seed=args.seed,
                        progress=not args.no_progress)
    result = train_from_csv(args.log, opts)
    result.model.save(out)
    print("\n".join(summary_lines(result.summary)))
    print(f"wrote {out}")
    return 0


def _calibrate(args) -> int:
    from riskplan.dynamics.model_file import load_model
    from riskplan.dynamics.workflow import calibrate_from_csv, conformal_lines

    out = writable_file(args.out)
    window = {} if args.sustained_window is None else {"window_s": args.sustained_window}
    cset = calibrate_from_csv(args.log, load_model(args.model), args.confidence, tuple(args.resolution), args.seed,
                              **window)
    cset.save(out)
    print("\n".join(conformal_lines(cset)))
    print(f"wrote {out}")
    return 0


def _build_default(args) -> int:
    from riskplan.dynamics.workflow import build_default, conformal_lines, summary_lines
    from riskplan.dynamics.training import TrainOptions

    res = build_default(args.out_dir, args.duration, args.seed, TrainOptions(seed=args.seed, max_steps=args.max_steps))
    print("\n".join(summary_lines(res["summary"]) + conformal_lines(res["conformal_set"])))
    print(f"wrote {res['model']} and {res['conformal']}")
    return 0


def _show(args) -> int:
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.dynamics.workflow import conformal_lines, summary_lines

    m = load_model(args.model)
    print(f"model {m.source}")
    print(f"  {m.rover!r}")
    print(f"  hidden {list(m.hidden)}, tanh; Lipschitz bound {m.lipschitz_bound:.3f}")
    if "training" in m.metadata:
        print("\n".join("  " + l for l in summary_lines(m.metadata["training"])))
    c = load_conformal(args.conformal)
    print(f"conformal set {c.source}")
    print("\n".join("  " + l for l in conformal_lines(c)))
    return 0
