"""`riskplan check` and `riskplan show`: validate a scenario, draw its risk map."""

from __future__ import annotations

from riskplan.cli.output import writable_file


def register(sub) -> None:
    p = sub.add_parser("check", help="validate a scenario file and print a summary")
    p.add_argument("scenario", help="scenario YAML file, or the name of a bundled scenario (e.g. paper)")
    p.add_argument("--write-json", metavar="PATH", help="also write the validated scenario as JSON (for riskplan_plan)")
    p.set_defaults(run=_check)

    p = sub.add_parser("show", help="draw a scenario's RiskMap with its obstacles and uncertainty bands")
    p.add_argument("scenario", help="scenario YAML file or bundled scenario name")
    p.add_argument("--out", default="risk.png", help="figure file (png, pdf, svg); default risk.png")
    p.add_argument("--resolution", type=float, default=0.02, help="grid step of the heat map (m); default 0.02")
    p.set_defaults(run=_show)

    p = sub.add_parser("scenarios", help="list the bundled scenarios")
    p.set_defaults(run=_list)


def _check(args) -> int:
    from riskplan.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    print(scenario.summary())
    if args.write_json:
        from riskplan.files import write_json_atomic
        out = write_json_atomic(writable_file(args.write_json, "--write-json"), scenario.to_dict())
        print(f"wrote {out}")
    print("ok")
    return 0


def _show(args) -> int:
    from riskplan.errors import RiskplanError
    from riskplan.scenario import load_scenario
    from riskplan.viz.risk_plot import save_risk_map

    if not args.resolution > 0:
        raise RiskplanError(f"--resolution must be > 0, got {args.resolution}")
    scenario = load_scenario(args.scenario)
    out = save_risk_map(scenario, writable_file(args.out), args.resolution)
    print(f"wrote {out}")
    return 0


def _list(args) -> int:
    from riskplan.scenario import bundled_scenarios, load_scenario

    for name, path in sorted(bundled_scenarios().items()):
        s = load_scenario(path)
        print(f"{name:14s} {len(s.obstacles):2d} obstacles  {s.description}")
    return 0
