"""`riskplan drive SCENARIO --out DIR`: a simulated mission (riskplan.drive) in a world drawn from the scenario:
DIR/drive.json, DIR/drive.png, and with --animation DIR/drive.gif (or .mp4), with --bag a rosbag2.

Exit status: 0 reached; 3 stopped safely (stopped_no_route, stopped_budget, stopped_terrain) or out of time; 4 collided (which
the design must never allow); 130 interrupted (Ctrl-C; the cycles so far are written); 2 bad input. The option
flags come from the DriveOptions tables (riskplan.cli.option_flags)."""

from __future__ import annotations

import sys

from riskplan.cli.option_flags import option_flags, overrides
from riskplan.cli.output import writable_dir
from riskplan.errors import RiskplanError

DRIVE_FLAGS = {"cycle_s": "--cycle", "commit_s": "--commit", "capture_every": "--capture-every",
               "max_time_s": "--max-time", "drift_per_m": "--drift-per-m", "terrain": "--terrain",
               "terrain_after": "--terrain-after", "terrain_change_s": "--terrain-change",
               "knowledge": "--knowledge", "stop_after": "--stop-after", "perceive_s": "--perceive-time",
               "view_clearance_m": "--view-clearance"}
PLANNING_FLAGS = {"first_iterations": "--first-iterations", "replan_iterations": "--replan-iterations",
                  "deliberate_iterations": "--deliberate-iterations", "deliberate_again_m": "--deliberate-again",
                  "deliberate_again_seen_m2": "--deliberate-again-seen",
                  "refine": "--refine", "risk_weight": "--risk-weight", "risk_budget": "--risk-budget",
                  "iteration_s": "--iteration-time", "improve_every": "--improve-every",
                  "flip_margin": "--flip-margin", "unknown": "--unknown", "rock_cover": "--rock-cover",
                  "unknown_detour_m": "--unknown-detour", "guide": "--no-guide"}
CAMERA_FLAGS = {"fov_deg": "--fov", "range_m": "--range"}
ADAPTIVE_FLAGS = {"enabled": "--no-adapt", "on_shift": "--on-shift"}
EXIT = {"reached": 0, "stopped_no_route": 3, "stopped_budget": 3, "stopped_terrain": 3, "timeout": 3, "collided": 4,
        "interrupted": 130}


def register(sub) -> None:
    from riskplan.driving.options import ON_SHIFT, AdaptiveOptions
    from riskplan.driving.options import KNOWLEDGE, CameraOptions, DriveOptions, DrivePlanning
    from riskplan.driving.peers import PEERS
    from riskplan.dynamics.simulator import TERRAINS
    from riskplan.option_table import rows
    from riskplan.planning.problem import UNKNOWN_MODES

    p = sub.add_parser("drive", help="a simulated mission: perceive, plan, drive and replan to the goal")
    p.add_argument("scenario", help="scenario YAML file or bundled scenario name: the world is drawn from it")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--seed", type=int, default=0, help="the world's draw, the captures' noise, the slip and the "
                                                       "drift (default 0)")
    p.add_argument("--planner", default="riskplan", choices=PEERS,
                   help="riskplan (default), or a peer of the drive benchmark (riskplan.driving.peers)")
    flags = option_flags(p, rows(DriveOptions), DRIVE_FLAGS,
                         choices={"terrain": tuple(TERRAINS), "knowledge": KNOWLEDGE,
                                  "terrain_after": ("",) + tuple(TERRAINS)})
    flags += option_flags(p, rows(DrivePlanning), PLANNING_FLAGS, prefix="planning.",
                          choices={"unknown": UNKNOWN_MODES})
    flags += option_flags(p, rows(CameraOptions), CAMERA_FLAGS, prefix="camera.")
    flags += option_flags(p, rows(AdaptiveOptions), ADAPTIVE_FLAGS, prefix="adaptive.",
                          choices={"on_shift": ON_SHIFT})
    p.add_argument("--animation", metavar="FILE", help="also write an animation, one frame per cycle (.gif, or .mp4 "
                                                      "with ffmpeg), in the output folder")
    p.add_argument("--bag", metavar="BAG", help="also write the drive as a rosbag2 (MCAP; BAG.mcap or BAG: a new "
                                                "folder; needs riskplan[ros]; see docs/ros.md)")
    p.add_argument("--no-figure", action="store_true", help="no drive.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(run=_drive, option_flags=flags)


def drive_options(args):
    """DriveOptions from the flags given; a value the tables refuse names its flag (RiskplanError)."""
    from riskplan.driving.options import DriveOptions
    from riskplan.option_table import from_overrides

    given = overrides(args, args.option_flags)
    try:
        return from_overrides(DriveOptions, given)
    except ValueError as e:
        named = [f.flag for f in args.option_flags
                 if getattr(args, f.dest) is not None and f.path.split(".")[-1] in str(e)]
        raise RiskplanError(f"{', '.join(named)}: {e}" if named else str(e)) from None


def _drive(args) -> int:
    from pathlib import Path

    from riskplan.driving import drive
    from riskplan.driving.peers import drive_planner
    from riskplan.driving.record import write_drive_json
    from riskplan.dynamics import load_conformal, load_model
    from riskplan.ros import bag_folder
    from riskplan.scenario import load_scenario

    options = drive_options(args)
    scenario = load_scenario(args.scenario)
    out = writable_dir(args.out)
    bag = bag_folder(args.bag) if args.bag else None
    if args.animation and Path(args.animation).suffix.lower() not in (".gif", ".mp4"):
        raise RiskplanError(f"--animation: an animation is a .gif or an .mp4, got {args.animation!r}")
    model, conformal = load_model(), load_conformal()
    planner, options = drive_planner(args.planner, options, model, conformal)
    result = drive(scenario, options, args.seed, planner=planner, model=model, conformal=conformal,
                   progress=not args.no_progress)
    path = write_drive_json(out / "drive.json", result, scenario.name)
    s = result.summary
    reached = f"in {s['time_to_goal_s']:.1f} s" if s["time_to_goal_s"] is not None else "-"
    lat = s["replan_latency_s"]
    print(f"{result.status}: {reached}, {s['distance_m']:.2f} m driven, {s['replans']} replans, "
          f"{s['path_flips']} path flips, {s['waited_cycles']} cycles waiting, collisions {s['collisions']}")
    if lat["p50"] is not None:
        print(f"replan latency (measured): p50 {lat['p50']:.3f} s, p99 {lat['p99']:.3f} s over {lat['n']} replans")
    if s["terrain_shift_t"] is not None:
        print(f"terrain outside the model: flagged at {s['terrain_shift_t']:.1f} s")
    print(f"wrote {path}")
    if not args.no_figure:
        from riskplan.viz.drive_plot import save_drive_figure
        print(f"wrote {save_drive_figure(result, out / 'drive.png')}")
    if args.animation:
        from riskplan.viz.drive_plot import save_drive_animation
        print(f"wrote {save_drive_animation(result, out / Path(args.animation).name)}")
    if bag is not None:
        from riskplan.ros.drive_bag import write_drive_bag
        print(f"wrote {write_drive_bag(bag, result)}")
    if result.status == "interrupted":
        print("interrupted: the cycles so far are written", file=sys.stderr)
    return EXIT[result.status]
