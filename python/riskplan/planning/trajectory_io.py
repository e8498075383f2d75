"""``trajectory.json`` (format ``riskplan.trajectory/1``): the plan file the
CLI, the Python API and the on-board C++ planner (``riskplan_plan``) all write.

Required keys::

    format     "riskplan.trajectory/1"
    scenario   scenario name
    states     [[x, y, theta, v_x, omega], ...]   K + 1 knots (m, m, rad, m/s, rad/s)
    controls   [[v_cmd, omega_cmd], ...]          K edges (m/s, rad/s)
    durations  [...]                              K edge durations (s)
    dense      [[t, x, y, theta, v_x, omega], ...] every nominal substep (s, ...)
    metrics    {joint_collision_risk, control_cost, min_clearance, plan_time_s, ...}  of the final stage
    stages     {"aorrt": {"metrics": {...}}, "scp": {...}, ...}

``metrics.joint_collision_risk`` is the paper's R_traj over knots 1..K of
``states``; ``metrics.collision_probability`` (and ``_worst``) the predicted
probability that the tracked plan collides (riskplan.planning.collision_probability);
``validation`` (with ``--validate``) the Monte Carlo rate it predicts.
Extra keys: ``status``, ``substeps``, ``edge_cvar``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.files import read_json, write_json_atomic

FORMAT = "riskplan.trajectory/1"
REQUIRED = ("format", "scenario", "states", "controls", "durations", "dense", "metrics", "stages")


def trajectory_document(scenario_name: str, final, stages: dict, status: str) -> dict:
    """``final``: an object with states, controls, durations, dense, metrics (the last stage's plan)."""
    doc = {
        "format": FORMAT,
        "scenario": scenario_name,
        "status": status,
        "states": np.asarray(final.states).tolist(),
        "controls": np.asarray(final.controls).tolist(),
        "durations": np.asarray(final.durations).tolist(),
        "dense": np.asarray(final.dense).tolist(),
        "metrics": dict(final.metrics),
        "stages": stages,
    }
    if hasattr(final, "substeps"):
        doc["substeps"] = np.asarray(final.substeps).astype(int).tolist()
    if hasattr(final, "edge_cvar"):
        doc["edge_cvar"] = np.asarray(final.edge_cvar).tolist()
    return doc


def write_trajectory(path, doc: dict) -> Path:
    """Write atomically; non-finite metrics (min_clearance with no obstacles) are written as null."""
    return write_json_atomic(path, doc)


def read_trajectory(path) -> dict:
    path = Path(path)
    doc = read_json(path, "trajectory file")
    if not isinstance(doc, dict):
        raise RiskplanError(f"{path}: not a trajectory file (expected a JSON object)")
    missing = [k for k in REQUIRED if k not in doc]
    if missing:
        raise RiskplanError(f"{path}: not a trajectory file, missing {', '.join(missing)}")
    if doc["format"] != FORMAT:
        raise RiskplanError(f"{path}: unsupported trajectory format {doc['format']!r} (expected {FORMAT!r})")
    return doc
