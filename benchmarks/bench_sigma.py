"""Does a perceived sigma mean what it says? Each perceived rock's boundary error against the drawn world, in
units of the sigma perception gave it, binned as the plan-level reliability report bins predictions (issue #40).

The collision probability (riskplan.planning.collision_probability) reads a rock's sigma as "the true boundary
lies N(0, sigma) off the perceived one". So, per perceived rock: its error e (m) is the median, over points spaced
along its perceived boundary, of the signed distance from each point to the true world (positive: the perceived
rock is larger than the rock there; negative: the rock reaches out past it), and z = e / sigma. If sigma is
honest, z is standard normal: |z| <= 1 for 68% of rocks and |z| <= 2 for 95% (the goal: 90-98% per bin).

Worlds: generated maps (``--seeds``, densities spread over 0.05-0.20, a world drawn from each: riskplan's drive
worlds), seen by the drive's mast camera (riskplan.driving.sensing.capture, perfect localisation: the drift term
is the odometry's and is not in question here) from the start facing the goal and from points 1.5 m apart on the
straight line towards it; 1, 2 and 3 captures merged (``captures`` bins). Bins: range from the nearest capture to
the footprint centre, the share of bearing sectors seen (the rule's coverage), captures.

    .venv/bin/python benchmarks/bench_sigma.py --out benchmarks/results_sigma.json | tee benchmarks/results_sigma.txt
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from riskplan.driving.options import CameraOptions
from riskplan.driving.sensing import capture, perceived_map
from riskplan.evaluation.worlds import draw_displacements, realized_world
from riskplan.files import write_json_atomic
from riskplan.perception import PerceptionOptions
from riskplan.perception.uncertainty import SigmaRule
from riskplan.scenario.generate import GeneratorOptions, generate_scenario
from riskplan.scenario.loader import scenario_from_dict

RANGE_BINS = (0.0, 2.0, 3.0, 4.0, 5.0, 7.0)
COVERAGE_BINS = (0.0, 0.2, 0.3, 0.4, 1.01)


def boundary_points(ob: dict, spacing_m: float = 0.05) -> np.ndarray:
    """(n, 2) points spaced about ``spacing_m`` along an obstacle's boundary (file format)."""
    if "circle" in ob:
        c, r = np.asarray(ob["circle"]["center"], dtype=float), float(ob["circle"]["radius"])
        a = np.linspace(0, 2 * np.pi, max(8, int(2 * np.pi * r / spacing_m)), endpoint=False)
        return c + r * np.column_stack([np.cos(a), np.sin(a)])
    v = np.asarray(ob["polygon"], dtype=float)
    out = []
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        n = max(1, int(np.hypot(*(b - a)) / spacing_m))
        out.append(a + np.linspace(0, 1, n, endpoint=False)[:, None] * (b - a))
    return np.vstack(out)


def world_of(seed: int, density: float):
    base = scenario_from_dict(generate_scenario(seed, GeneratorOptions(density=round(float(density), 3))))
    return base, realized_world(base, draw_displacements(base, seed))


def poses(base, world, step_m: float = 1.5, n: int = 3) -> list:
    """The start facing the goal, then points ``step_m`` apart towards it whose rover disc is clear (true world)."""
    a, b = base.start[:2], base.goal[:2]
    heading = float(np.arctan2(*(b - a)[::-1]))
    out = []
    for s in np.arange(0.0, np.hypot(*(b - a)), step_m):
        p = a + s * (b - a) / np.hypot(*(b - a))
        if world.sdf(p[None])[0] > 0.05:
            out.append(np.array([p[0], p[1], heading, 0.0, 0.0]))
        if len(out) == n:
            break
    return out


def rock_errors(seed: int, density: float, rule: SigmaRule, camera: CameraOptions) -> list:
    """Per perceived rock of each capture set: sigma, error e (m), z, range, coverage, captures."""
    base, world = world_of(seed, density)
    r = world.robot_radius
    rows, shots = [], []
    options = PerceptionOptions(sigma_rule=rule)
    for k, pose in enumerate(poses(base, world)):
        shots.append(capture(world, pose, pose, camera, seed=seed * 1009 + k))
        result, _ = perceived_map(shots, base, shots[0].origin, [], options)
        origins = np.array([c.origin[:2] for c in shots])
        for ob in result.obstacles:
            d = ob.to_dict(exact=True)
            pts = boundary_points(d)
            e = float(np.median(world.sdf(pts) + r))
            centre = pts.mean(axis=0)
            rows.append({"seed": seed, "density": round(float(density), 3), "captures": len(shots),
                         "sigma": float(ob.sigma), "error_m": e, "z": e / float(ob.sigma),
                         "range_m": float(np.min(np.hypot(*(origins - centre).T))), "coverage": float(ob.coverage)})
    return rows


def _bin_rows(rows, key, edges):
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = [x for x in rows if lo <= x[key] < hi]
        if sel:
            z = np.abs([x["z"] for x in sel])
            out.append({"bin": f"{key} {lo:g}-{hi:g}", "n": len(sel), "median_abs_z": float(np.median(z)),
                        "within_1sigma": float(np.mean(z <= 1)), "within_2sigma": float(np.mean(z <= 2)),
                        "median_sigma_m": float(np.median([x["sigma"] for x in sel])),
                        "median_error_m": float(np.median([x["error_m"] for x in sel])),
                        "larger_than_true": float(np.mean([x["error_m"] > 0 for x in sel]))})
    return out


def summarise(rows: list) -> dict:
    z = np.abs([x["z"] for x in rows])
    return {"rocks": len(rows), "median_abs_z": float(np.median(z)), "within_1sigma": float(np.mean(z <= 1)),
            "within_2sigma": float(np.mean(z <= 2)),
            "bins": _bin_rows(rows, "range_m", RANGE_BINS) + _bin_rows(rows, "coverage", COVERAGE_BINS)
            + _bin_rows(rows, "captures", (1, 2, 3, 4))}


def report(s: dict, title: str) -> str:
    lines = [f"{title}: {s['rocks']} perceived rocks; median |z| {s['median_abs_z']:.2f} (a standard normal: "
             f"0.67); |z| <= 1: {s['within_1sigma']:.0%} (68%), |z| <= 2: {s['within_2sigma']:.0%} (95%; goal "
             f"90-98% per bin)",
             f"{'bin':>16s} {'rocks':>6s} {'med |z|':>8s} {'<=1 sig':>8s} {'<=2 sig':>8s} {'med sigma m':>12s} "
             f"{'med error m':>12s} {'larger':>7s}"]
    for b in s["bins"]:
        lines.append(f"{b['bin']:>16s} {b['n']:6d} {b['median_abs_z']:8.2f} {b['within_1sigma']:8.0%} "
                     f"{b['within_2sigma']:8.0%} {b['median_sigma_m']:12.3f} {b['median_error_m']:12.3f} "
                     f"{b['larger_than_true']:7.0%}")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=str, default="401-440", help="world seeds, a range a-b (default 401-440)")
    ap.add_argument("--out", type=Path, default=None, help="write the rows and summary as JSON here")
    args = ap.parse_args()
    lo, hi = (int(v) for v in args.seeds.split("-"))
    seeds = list(range(lo, hi + 1))
    densities = np.linspace(0.05, 0.20, len(seeds))
    camera, rule = CameraOptions(), SigmaRule()
    t0, rows = time.perf_counter(), []
    for i, (seed, density) in enumerate(zip(seeds, densities)):
        rows += rock_errors(seed, density, rule, camera)
        print(f"  world {i + 1}/{len(seeds)}: {len(rows)} rocks", file=sys.stderr, flush=True)
    s = summarise(rows)
    print(report(s, f"seeds {args.seeds}, densities 0.05-0.20, the default SigmaRule"))
    print(f"({time.perf_counter() - t0:.0f} s)")
    if args.out:
        write_json_atomic(args.out, {"seeds": args.seeds, "rule": rule.to_dict(), "summary": s, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
