"""drive.json: a mission's record (format ``riskplan.drive/1``), written atomically.

Top-level keys, for other tools to read:

- ``status``: reached, stopped_no_route, stopped_budget, stopped_terrain, collided, timeout or interrupted
  (riskplan.driving.result.STATUSES);
- ``world``: the drawn world, a scenario document in the file format (docs/scenarios.md);
- ``true_path``: (T, 5) [x, y, theta, v_x, omega] on the plant, one controller step (``controller_dt_s``) apart
  from t = 0 (m, rad, m/s, rad/s);
- ``cycles``: per cycle: ``t`` (s), ``true_pose`` and ``believed_pose`` (5,), ``plan_status`` (none, kept,
  replanned, view, stopping), ``predicted_collision_probability`` (of the route ahead on that cycle's map; null
  when there is none), ``replanned`` and ``reason``, ``waited``, ``flip``, ``charged_s`` (the simulated time
  charged to its plan), ``plan_info`` and ``latency`` (each stage's measured seconds: capture_s, perceive_s,
  check_s, plan_s (all planning of the cycle) and replan_s (the goal's plan alone));
- ``summary``: collisions, replans, time_to_goal_s, distance_m, replan_latency_s {p50, p99, n} (measured: the goal's
  plan on the kept tree, without views or deliberation), plan_latency_s, cycle_latency_s, charged_latency_s, waited_cycles, waited_cycles_plan_valid,
  path_flips, path_flips_per_10m, goal_error_m, cycles, captures, predicted_collision_probability (per adopted
  plan), dead_end (why the map had no way to the goal through seen-free and unknown space, for stopped_no_route;
  else null), optimistic_plans (adopted goal routes that crossed unseen space), optimistic_blocked (of those, how
  many the check later refused for a rock seen in that tail) and optimistic_blocked_prior (the rock-cover prior's
  expected count of such refusals, riskplan.driving.optimism.blocked_prior).

and beside them ``format``, ``scenario`` (the scenario's name), ``planner``, ``seed``, ``options`` (the
DriveOptions as data), ``controller_dt_s``, ``believed_path`` (T, 5) the believed states, as true_path, ``plans`` (every route
adopted: t (where it starts), cycle (the cycle that adopted it), goal, dense (N, 6)), ``captures`` (t, believed
and true camera origin) and ``final_map`` (the last map planned on, a scenario document). The measured latencies are the only values a seed does not fix
(:data:`MEASURED`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from riskplan.files import write_json_atomic

FORMAT = "riskplan.drive/1"

#: where drive.json holds measured (machine-dependent) values: per cycle "latency", and these summary keys
MEASURED = ("replan_latency_s", "plan_latency_s", "cycle_latency_s")


def drive_document(result, scenario_name: str = "") -> dict:
    """The drive.json document of a riskplan.driving.DriveResult (module docstring)."""
    dt = float(np.diff(result.true_path[:2, 0])[0]) if len(result.true_path) > 1 else None
    return {
        "format": FORMAT,
        "status": result.status,
        "scenario": scenario_name,
        "planner": result.planner,
        "seed": int(result.seed),
        "options": result.options,
        "world": result.world,
        "controller_dt_s": dt,
        "true_path": np.round(result.true_path[:, 1:], 9).tolist(),
        "believed_path": np.round(result.believed_path[:, 1:], 9).tolist(),
        "cycles": list(result.cycles),
        "plans": [{"t": p["t"], "cycle": p.get("cycle"), "goal": p["goal"], "dense": np.round(p["dense"], 9).tolist()}
                  for p in result.plans],
        "captures": [{"t": c.t, "origin": c.origin.tolist(), "true_origin": c.true_origin.tolist(),
                      "points": int(len(c.points))} for c in result.captures],
        "final_map": result.final_map,
        "summary": result.summary,
    }


def without_measured(doc: dict) -> dict:
    """A drive.json document without its measured latencies: what the seed determines."""
    out = dict(doc, cycles=[{k: v for k, v in c.items() if k != "latency"} for c in doc["cycles"]])
    out["summary"] = {k: v for k, v in doc["summary"].items() if k not in MEASURED}
    return out


def write_drive_json(path, result, scenario_name: str = "") -> Path:
    """Write drive.json atomically (a reader sees the old file or the new one, never a part)."""
    return write_json_atomic(Path(path), drive_document(result, scenario_name))


__all__ = ["FORMAT", "MEASURED", "drive_document", "without_measured", "write_drive_json"]
