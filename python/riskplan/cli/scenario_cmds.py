"""`riskplan check` and `riskplan show`: validate a scenario, draw its risk map."""

from __future__ import annotations

from riskplan.cli.option_flags import option_flags, overrides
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
    p.add_argument("--map-server", metavar="MAP.yaml",
                   help="also write the RiskMap as a nav2 map_server map: MAP.yaml and MAP.pgm (mode scale, "
                        "occupancy = RiskMap; see docs/ros.md)")
    p.add_argument("--map-resolution", type=float, default=0.05, help="cell size of the map_server map (m); default 0.05")
    p.add_argument("--occupied-thresh", type=float, default=0.65,
                   help="map_server occupied_thresh: cells with RiskMap above it load as occupied (default 0.65, "
                        "nav2's; about 0.93 sigma from an obstacle's boundary)")
    p.add_argument("--free-thresh", type=float, default=0.01,
                   help="map_server free_thresh: cells with RiskMap below it load as free (default 0.01)")
    p.add_argument("--map-interior", choices=("occupied", "risk"), default="occupied",
                   help="cells where the rover disc overlaps an obstacle: 'occupied' (default) or the bare RiskMap, "
                        "which falls to 0 deep inside")
    p.set_defaults(run=_show)

    p = sub.add_parser("scenarios", help="list the bundled scenarios; 'scenarios generate' makes a random one")
    p.set_defaults(run=_list)
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    g = actions.add_parser("generate", help="a seeded random scenario: rocks of mixed sigma, a guaranteed route",
                           description="Write a seeded random scenario (riskplan.scenario.generate): circles and "
                                       "convex polygons covering --density of the workspace, each with a sigma "
                                       "drawn from --sigma-mix, none overlapping, start and goal kept clear, and a "
                                       "start-goal route left open. The same seed and options give the same file.")
    g.add_argument("--seed", type=int, required=True, help="generator seed (>= 0)")
    g.add_argument("--out", required=True, help="scenario YAML to write")
    from riskplan.option_table import rows
    from riskplan.scenario.generate import GeneratorOptions

    table = rows(GeneratorOptions)
    flags = option_flags(g, table, {"density": "--density", "workspace": "--workspace",
                                    "circle_fraction": "--circle-fraction", "size": "--size"},
                         metavars={"workspace": ("WIDTH", "HEIGHT"), "size": ("MIN", "MAX")}, keep_defaults=True)
    mix = " ".join(f"{sigma:g}:{weight:g}" for sigma, weight in GeneratorOptions().sigma_mix)
    g.add_argument("--sigma-mix", nargs="+", metavar="SIGMA:WEIGHT", default=mix.split(),
                   help=f"boundary uncertainties (m) and their relative weights (default {mix})")
    g.set_defaults(generator_flags=flags)
    g.set_defaults(run=_generate)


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
    if args.map_server:
        from riskplan.ros.map_server import write_map_server
        y, pgm = write_map_server(scenario, writable_file(args.map_server, "--map-server"), args.map_resolution,
                                  args.occupied_thresh, args.free_thresh, args.map_interior)
        print(f"wrote {y} and {pgm} (nav2 map_server, {args.map_resolution:g} m cells)")
    return 0


def _sigma_mix(items) -> tuple:
    from riskplan.errors import RiskplanError

    mix = []
    for item in items:
        try:
            sigma, weight = (float(v) for v in item.split(":"))
        except ValueError:
            raise RiskplanError(f"--sigma-mix: expected SIGMA:WEIGHT (e.g. 0.05:0.3), got {item!r}") from None
        mix.append((sigma, weight))
    return tuple(mix)


def _generate(args) -> int:
    import yaml

    from riskplan.files import write_text_atomic
    from riskplan.scenario import scenario_from_dict
    from riskplan.scenario.generate import GeneratorOptions, generate_scenario

    options = GeneratorOptions(**overrides(args, args.generator_flags), sigma_mix=_sigma_mix(args.sigma_mix))
    doc = generate_scenario(args.seed, options)
    out = writable_file(args.out)
    scenario_from_dict(doc, source=str(out))  # the written file loads as is
    header = (f"# riskplan scenarios generate --seed {args.seed} --density {args.density:g} --sigma-mix "
              f"{' '.join(args.sigma_mix)} --workspace {args.workspace[0]:g} {args.workspace[1]:g} "
              f"--circle-fraction {args.circle_fraction:g} --size {args.size[0]:g} {args.size[1]:g}\n")
    write_text_atomic(out, header + yaml.safe_dump(doc, sort_keys=False))
    print(f"wrote {out}: {doc['description']}")
    return 0


def _list(args) -> int:
    from riskplan.scenario import bundled_scenarios, load_scenario

    for name, path in sorted(bundled_scenarios().items()):
        s = load_scenario(path)
        print(f"{name:14s} {len(s.obstacles):2d} obstacles  {s.description}")
    return 0
