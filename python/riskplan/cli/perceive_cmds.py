"""`riskplan perceive CLOUD --out scenario.yaml` (CLOUD: a PLY, PCD, NPY or XYZ file, or a ROS bag) and
`riskplan perceive simulate SCENARIO --out cloud.ply|.pcd|.npy|.xyz|.mcap`."""

from __future__ import annotations

import sys

import numpy as np

from riskplan.cli.option_flags import option_flags, options_from_flags
from riskplan.cli.output import writable_file
from riskplan.errors import RiskplanError
from riskplan.files import write_text_atomic


def register(sub) -> None:
    p = sub.add_parser("perceive", help="point cloud -> obstacles with sigma -> scenario; or 'perceive simulate'")
    p.add_argument("cloud", help="point cloud (.ply, .pcd, .npy, .xyz; N x 3 metres, z up), a ROS bag (.bag, .mcap, "
                                 ".db3 or a rosbag2 folder) with sensor_msgs/PointCloud2 messages, or 'simulate'")
    p.add_argument("scenario", nargs="?", help="with 'simulate': the scenario to simulate a cloud of")
    p.add_argument("--out", required=True, help="scenario YAML to write (or the cloud, with 'simulate')")
    p.add_argument("--origin", type=float, nargs=3, action="append", metavar=("X", "Y", "Z"),
                   help="sensor origin (m); repeat for merged captures (default: the scenario's start, 0.6 m up; "
                        "for perceive: 0 0 0.6; for a bag: from its /tf, and required when the bag has none)")
    p.add_argument("--topic", help="bag: the PointCloud2 topic (default: the bag's only one)")
    p.add_argument("--time", type=float, metavar="S",
                   help="bag: use only the message nearest to S seconds after the bag's start (default: merge all)")
    p.add_argument("--start", type=float, nargs="+", help="start x y [theta] (default: the first origin)")
    p.add_argument("--goal", type=float, nargs="+", help="goal x y [theta] (required unless simulating)")
    p.add_argument("--name", default="perceived")
    p.add_argument("--workspace", type=float, nargs=2, metavar=("W", "H"),
                   help="workspace of the scenario, width and height from (0, 0) in metres (default: the cloud's "
                        "extent); the figure shows this area")
    p.add_argument("--no-unknown", action="store_true",
                   help="list only the detected obstacles; by default the space no capture saw (shadows, beyond "
                        "range) is added as obstacles, so that no plan drives where the sensor did not look")
    from riskplan.option_table import rows
    from riskplan.perception.uncertainty import SigmaRule

    flags = option_flags(p, rows(SigmaRule), {"drift_per_m": "--drift-per-m"}, metavars={"drift_per_m": "D"})
    p.set_defaults(sigma_flags=flags)
    p.add_argument("--figure", help="top view of the cloud and the recovered obstacles (png)")
    p.add_argument("--truth", help="scenario with the true obstacles, drawn in the figure")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--ascii", action="store_true", help="with 'simulate': write an ASCII PLY or PCD")
    p.add_argument("--resolution", type=float, default=0.25, help="with 'simulate': ray spacing (degrees); default 0.25")
    p.set_defaults(run=_run)


def _state(v, what):
    if v is None:
        return None
    if len(v) not in (2, 3):
        raise RiskplanError(f"--{what}: expected x y [theta], got {len(v)} numbers")
    return [v[0], v[1], v[2] if len(v) == 3 else 0.0, 0.0, 0.0]


def _run(args) -> int:
    if args.cloud == "simulate":
        return _simulate(args)
    if args.scenario is not None:
        raise RiskplanError(f"unexpected argument {args.scenario!r} (only 'perceive simulate' takes a scenario)")
    import yaml

    from riskplan.perception import PerceptionOptions, UnknownSpaceOptions, perceive
    from riskplan.perception.pipeline import to_scenario_dict
    from riskplan.perception.uncertainty import SigmaRule
    from riskplan.scenario import load_scenario, scenario_from_dict

    rule = options_from_flags(SigmaRule, args, args.sigma_flags)  # each sigma gets D x its distance from the start
    options = PerceptionOptions(unknown=UnknownSpaceOptions(enabled=not args.no_unknown), sigma_rule=rule)
    origins, pts, dropped = _read_input(args)
    if dropped:
        print(f"note: dropped {dropped} non-finite points", file=sys.stderr)
    result = perceive(pts, origins, options, dropped_nonfinite=dropped)
    if result.voxel_m:
        print(f"note: {result.n_input} points voxel-downsampled to {result.n_used} ({result.voxel_m:.3g} m voxels)",
              file=sys.stderr)
    start = _state(args.start, "start") or [origins[0, 0], origins[0, 1], 0.0, 0.0, 0.0]
    goal = _state(args.goal, "goal")
    if goal is None:
        raise RiskplanError("--goal x y [theta] is required")
    if args.workspace is not None and not all(np.isfinite(w) and w > 0 for w in args.workspace):
        raise RiskplanError(f"--workspace: expected a width and a height > 0 (m), got {args.workspace}")
    doc = to_scenario_dict(result, args.name, start, goal, workspace=args.workspace)
    out = writable_file(args.out)
    perceived = scenario_from_dict(doc, source=str(out))  # the written file must load as is
    unknown = [perceived.obstacles[i] for i in perceived.of_kind("unknown")]
    write_text_atomic(out, yaml.safe_dump(doc, sort_keys=False))
    print(f"{len(result.obstacles)} obstacles from {result.n_used} points ({result.n_obstacle_points} above ground)")
    print(f"sigma: from the cloud, with {rule.drift_per_m:g} x the distance from the start (localisation drift) "
          "in quadrature")
    for i, (o, written) in enumerate(zip(result.obstacles, doc["obstacles"])):
        f = o.footprint
        print(f"  [{i}] {f.kind:7s} centre ({f.center[0]:.2f}, {f.center[1]:.2f}) m, size {f.radius:.2f} m, "
              f"sigma {written['sigma']:.3f} m (cloud {o.sigma:.3f} m: range {o.range_m:.1f} m, "
              f"coverage {o.coverage:.2f})")
    if unknown:
        sig = [u.sigma for u in unknown]
        print(f"unknown space: {len(unknown)} obstacles of kind 'unknown', convex polygons over what no "
              f"capture saw (sigma {min(sig):.3g}-{max(sig):.3g} m; --no-unknown leaves them out)")
    elif not args.no_unknown:
        print("unknown space: none (every part of the workspace was seen)")
    view = None if args.no_unknown else _print_route(result, perceived)
    print(f"wrote {out}")
    if args.figure:
        from riskplan.viz.perception_plot import save_perception_figure
        truth = load_scenario(args.truth) if args.truth else None
        regions = result.unknown_regions(doc["workspace"], start, goal, doc["robot"]["radius"])
        figure = save_perception_figure(pts, result, writable_file(args.figure, "--figure"), truth, origins,
                                        unknown=regions, workspace=args.workspace, next_view=view)
        print(f"wrote {figure}")
    return 0


def _print_route(result, perceived):
    """Print whether the seen space holds a route, and if not, where to capture next
    (riskplan.perception.next_view); returns that view (2,) m or None."""
    from riskplan.perception.next_view import NextViewOptions, next_best_view

    plan = next_best_view(result, perceived)
    margin = NextViewOptions().clearance_m
    if plan.route_seen:
        print(f"route: the seen space holds one to the goal (grid check, {margin:g} m clearance)")
    elif plan.view is not None:
        print(f"route: none through the seen space; next best view: capture from ({plan.view[0]:.2f}, "
              f"{plan.view[1]:.2f}) m, {plan.drive_m:.1f} m of driving through seen space "
              f"({plan.unknown_ahead_m:.1f} m of the way on is unseen)")
    else:
        print(f"route: none through the seen space, and no next view would show one: {plan.reason}")
    return plan.view


def _read_input(args):
    """(sensor origins (k, 3), points (N, 3), non-finite points dropped) of a cloud file or a bag."""
    from riskplan.perception import read_cloud
    from riskplan.ros.bag_clouds import is_bag, read_bag_cloud

    if is_bag(args.cloud):
        bag = read_bag_cloud(args.cloud, args.topic, args.time, args.origin)
        when = f"the message at {args.time:g} s" if args.time is not None else f"{bag.n_messages} message(s)"
        print(f"note: {bag.topic}: {when}, {len(bag.points)} points in frame {bag.frame!r}, sensor origin(s) from "
              f"{bag.origin_source}", file=sys.stderr)
        if bag.note:
            print(f"note: {bag.note}", file=sys.stderr)
        return bag.origins, bag.points, bag.dropped_nonfinite
    if args.topic is not None or args.time is not None:
        raise RiskplanError(f"--topic and --time apply to ROS bags; {args.cloud} is a cloud file")
    pts, dropped = read_cloud(args.cloud)
    if args.origin:
        return np.array(args.origin), pts, dropped
    from riskplan.perception.cloud_io import read_cloud_origins
    held = read_cloud_origins(args.cloud)
    if held is not None:
        print(f"note: sensor origin(s) from {args.cloud}'s header: {len(held)}", file=sys.stderr)
        return held, pts, dropped
    print(f"note: {args.cloud} carries no sensor origin: (0, 0, 0.6) m assumed (give --origin X Y Z)", file=sys.stderr)
    return np.array([[0.0, 0.0, 0.6]]), pts, dropped


def _simulate(args) -> int:
    from riskplan.perception import simulate_cloud, write_ply
    from riskplan.scenario import load_scenario

    if args.scenario is None:
        raise RiskplanError("perceive simulate: give the scenario to simulate, e.g. 'riskplan perceive simulate paper'")
    s = load_scenario(args.scenario)
    origins = np.array(args.origin if args.origin else [[s.start[0], s.start[1], 0.6]])
    if not args.resolution > 0:
        raise RiskplanError(f"--resolution must be > 0, got {args.resolution}")
    from riskplan.perception import StereoSensor
    sensor = StereoSensor(azimuth_step_deg=args.resolution, elevation_step_deg=args.resolution)
    out = writable_file(args.out)
    if out.suffix.lower() == ".mcap":  # a rosbag2 folder (MCAP): one PointCloud2 per origin, each with its /tf
        from riskplan.ros import bag_folder
        from riskplan.ros.bag_clouds import write_cloud_bag
        folder = bag_folder(out)
        clouds = [simulate_cloud(s, sensor, seed=args.seed + i, origins=o[None]) for i, o in enumerate(origins)]
        write_cloud_bag(folder, clouds, origins)
        print(f"wrote {folder} (rosbag2, MCAP): {sum(len(c) for c in clouds)} points in {len(clouds)} "
              f"PointCloud2 message(s) on /points, frame 'sensor', with /tf from 'map'")
        return 0
    pts = simulate_cloud(s, sensor, seed=args.seed, origins=origins)
    if out.suffix.lower() == ".pcd":
        from riskplan.perception.cloud_io import write_pcd
        write_pcd(out, pts, "ascii" if args.ascii else "binary")
    elif out.suffix.lower() == ".npy":
        np.save(out, pts)
    elif out.suffix.lower() == ".ply":
        write_ply(out, pts, binary=not args.ascii, origins=origins)
    else:
        np.savetxt(out, pts, fmt="%.5f")
    print(f"wrote {out}: {len(pts)} points from {len(origins)} origin(s)")
    return 0
