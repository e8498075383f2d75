"""From case records (``run_case``) to table rows: median and spread of each
metric per (planner, stage), and their markdown rendering."""

from __future__ import annotations

import math

import numpy as np

# (key in the row, header, where it comes from in a stage record, format)
COLUMNS = (
    ("joint_collision_risk", "R_traj", ("metrics", "joint_collision_risk"), ".3g"),
    ("collision_probability", "P(collision)", ("metrics", "collision_probability"), ".3g"),
    ("control_cost", "control cost", ("metrics", "control_cost"), ".3f"),
    ("min_clearance", "min clearance (m)", ("metrics", "min_clearance"), ".3f"),
    ("mc_collision_rate", "MC collision rate", ("montecarlo", "collision_rate"), ".3f"),
    ("mc_rms_tracking_error_m", "RMS tracking (m)", ("montecarlo", "rms_tracking_error_m"), ".3f"),
)


def stat(values) -> dict:
    """{"median", "min", "max", "n"} of finite values (NaN statistics when there are none)."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"median": float("nan"), "min": float("nan"), "max": float("nan"), "n": 0}
    return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()), "n": int(v.size)}


def stage_value(stage_record: dict, path: tuple):
    node = stage_record
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return float(node)


def rows(records: list, labels: list, stages: list) -> list:
    """One row per (label, stage) in the given order; a case contributes to a
    stage's row only when that stage produced a trajectory."""
    out = []
    for label in labels:
        mine = [r for r in records if r is not None and r["label"] == label]
        for stage in stages:
            present = [r["stages"][stage] for r in mine if stage in r["stages"] and r["stages"][stage]["metrics"]]
            row = {"planner": label, "stage": stage, "cases": len(present),
                   "seeds": sorted(r["seed"] for r in mine if stage in r["stages"] and r["stages"][stage]["metrics"])}
            for key, _, path, _ in COLUMNS:
                row[key] = stat(stage_value(s, path) for s in present)
            out.append(row)
    return out


def cell(s: dict, fmt: str) -> str:
    if s["n"] == 0:
        return "–"
    if s["n"] == 1 or s["min"] == s["max"]:
        return format(s["median"], fmt)
    return f"{format(s['median'], fmt)} [{format(s['min'], fmt)}, {format(s['max'], fmt)}]"


def markdown_table(table_rows: list, columns=COLUMNS) -> str:
    """Median [min, max] over the cases of each row."""
    head = "| planner | stage | n | " + " | ".join(c[1] for c in columns) + " |"
    sep = "|" + "---|" * (3 + len(columns))
    lines = [head, sep]
    for r in table_rows:
        cells = [cell(r[key], fmt) for key, _, _, fmt in columns]
        lines.append(f"| {r['planner']} | {r['stage']} | {r['cases']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def find_row(table_rows: list, planner: str, stage: str) -> dict | None:
    return next((r for r in table_rows if r["planner"] == planner and r["stage"] == stage), None)
