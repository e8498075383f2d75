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

And the true rock the map calls seen and free: the true boundary points near perceived rocks that lie outside every
perceived footprint and every unknown polygon, where a committed prefix may be planned (only sigma stands between
the rover and them), with their depth in metres and in sigma.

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
from riskplan.scenario.model import core_shape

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
    rows, shots, surprises = [], [], []
    options = PerceptionOptions(sigma_rule=rule)
    for k, pose in enumerate(poses(base, world)):
        shots.append(capture(world, pose, pose, camera, seed=seed * 1009 + k))
        result, doc = perceived_map(shots, base, shots[0].origin, [], options)
        unknown = [core_shape(o) for o in doc["obstacles"] if o.get("kind") == "unknown"]
        origins = np.array([c.origin[:2] for c in shots])
        for ob in result.obstacles:
            d = ob.to_dict(exact=True)
            pts = boundary_points(d)
            local = world.sdf(pts) + r
            e = float(np.median(local))
            centre = pts.mean(axis=0)
            fp = ob.footprint
            rows.append({"seed": seed, "density": round(float(density), 3), "captures": len(shots),
                         "sigma": float(ob.sigma), "error_m": e, "z": e / float(ob.sigma),
                         "range_m": float(np.min(np.hypot(*(origins - centre).T))), "coverage": float(ob.coverage),
                         # the rule's inputs (its terms with unit coefficients), so another rule can be scored
                         # without perceiving again: sigma does not change a footprint
                         "terms": SigmaRule.terms(ob.range_m, ob.density, fp.fit_residual, ob.coverage,
                                                  fp.radius).tolist(),
                         # the local error at the boundary points, 5/50/95% and the reach-out (most negative)
                         "local_m": [float(v) for v in np.quantile(local, LOCAL_QUANTILES)]})
        surprises.append(seen_free_rock(world, result, unknown, seed, len(shots)))
    return rows, surprises


def seen_free_rock(world, result, unknown, seed: int, captures: int, near_m: float = 0.6) -> dict:
    """The true rock the map calls seen and free: of the true boundary points within ``near_m`` of a perceived
    rock (the rocks the captures reached), how many lie outside every perceived footprint and every unknown
    polygon, where a committed prefix may go, and how deep (m, and in the nearest perceived rock's sigma)."""
    shapes = [(core_shape(o.to_dict(exact=True)), o.sigma) for o in result.obstacles]
    n, depth = 0, []
    if shapes:
        for ob in world.to_dict()["obstacles"]:
            for p in boundary_points(ob):
                d, sigma = min(((s.signed_distance(p), sg) for s, sg in shapes), key=lambda x: x[0])
                if d > near_m:
                    continue
                n += 1
                if d > 0.0 and all(u.signed_distance(p) > 0.0 for u in unknown):
                    depth.append((float(d), float(d / sigma)))
    return {"seed": seed, "captures": captures, "points": n, "seen_free": depth}


LOCAL_QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


def rescored(rows: list, k: np.ndarray) -> list:
    """The rows with sigma and z recomputed under coefficients ``k`` (the order of SigmaRule.terms)."""
    out = []
    for x in rows:
        sigma = float(np.sqrt(np.sum(np.square(k * np.asarray(x["terms"])))))
        out.append({**x, "sigma": sigma, "z": x["error_m"] / sigma,
                    "z_local": [v / sigma for v in x["local_m"]]})
    return out


def fit_coefficients(rows: list, start: np.ndarray) -> np.ndarray:
    """Coefficients that make every rock's local boundary errors N(0, sigma) most likely (maximum likelihood over
    the quantile points of :data:`LOCAL_QUANTILES` between 5% and 95%, each rock weighted alike); the floor is kept
    at least 5 mm. Scipy's L-BFGS-B on log coefficients."""
    from scipy.optimize import minimize
    t = np.square(np.array([x["terms"] for x in rows]))            # (n, 5)
    e = np.square(np.array([x["local_m"][1:-1] for x in rows]))     # (n, 5): 5%..95% local errors squared

    def nll(logk):
        var = t @ np.exp(2 * logk)
        return float(np.sum(np.log(var)[:, None] + e / var[:, None]))

    lo = np.log(np.maximum(start, 1e-6))
    bounds = [(np.log(0.005), None)] + [(np.log(1e-6), None)] * (len(start) - 1)
    res = minimize(nll, np.clip(lo, [b[0] for b in bounds], None), method="L-BFGS-B", bounds=bounds)
    return np.exp(res.x)


def _bin_rows(rows, key, edges):
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = [x for x in rows if lo <= x[key] < hi]
        if sel:
            z = np.abs([x["z"] for x in sel])
            zl = _local_abs_z(sel)
            out.append({"bin": f"{key} {lo:g}-{hi:g}", "n": len(sel), "median_abs_z": float(np.median(z)),
                        "within_1sigma": float(np.mean(z <= 1)), "within_2sigma": float(np.mean(z <= 2)),
                        "local_within_2sigma": float(np.mean(zl <= 2)),
                        "median_sigma_m": float(np.median([x["sigma"] for x in sel])),
                        "median_error_m": float(np.median([x["error_m"] for x in sel])),
                        "larger_than_true": float(np.mean([x["error_m"] > 0 for x in sel]))})
    return out


def _local_abs_z(rows: list) -> np.ndarray:
    """|z| of the local errors at the 5..95% quantile points of every rock's boundary, pooled."""
    return np.abs(np.concatenate([np.asarray(x["local_m"][1:-1]) / x["sigma"] for x in rows]))


def summarise(rows: list) -> dict:
    z = np.abs([x["z"] for x in rows])
    zl = _local_abs_z(rows)
    return {"rocks": len(rows), "median_abs_z": float(np.median(z)), "within_1sigma": float(np.mean(z <= 1)),
            "within_2sigma": float(np.mean(z <= 2)), "local_within_2sigma": float(np.mean(zl <= 2)),
            "reach_out_within_2sigma": float(np.mean([-x["local_m"][0] <= 2 * x["sigma"] for x in rows])),
            "bins": _bin_rows(rows, "range_m", RANGE_BINS) + _bin_rows(rows, "coverage", COVERAGE_BINS)
            + _bin_rows(rows, "captures", (1, 2, 3, 4))}


def summarise_seen_free(surprises: list) -> dict:
    n = sum(x["points"] for x in surprises)
    d = np.array([v for x in surprises for v in x["seen_free"]]).reshape(-1, 2)
    return {"points": n, "seen_free": len(d), "fraction": len(d) / max(n, 1),
            "depth_m_p50_max": [float(np.median(d[:, 0])), float(d[:, 0].max())] if len(d) else [0.0, 0.0],
            "depth_sigma_p50": float(np.median(d[:, 1])) if len(d) else 0.0}


def report_seen_free(s: dict) -> str:
    return (f"  true rock in seen-free space (outside every perceived footprint and unknown polygon): "
            f"{s['seen_free']} of {s['points']} true boundary points near perceived rocks ({s['fraction']:.1%}); "
            f"depth median {s['depth_m_p50_max'][0]:.3f} m ({s['depth_sigma_p50']:.1f} sigma), deepest "
            f"{s['depth_m_p50_max'][1]:.3f} m")


def report(s: dict, title: str) -> str:
    lines = [f"{title}: {s['rocks']} perceived rocks; median |z| {s['median_abs_z']:.2f} (a standard normal: "
             f"0.67); |z| <= 1: {s['within_1sigma']:.0%} (68%), |z| <= 2: {s['within_2sigma']:.0%} (95%; goal "
             f"90-98% per bin)",
             f"  local errors (5-95% of each boundary, pooled) within 2 sigma: {s['local_within_2sigma']:.0%}; "
             f"the farthest reach-out past the perceived boundary within 2 sigma: {s['reach_out_within_2sigma']:.0%}",
             f"{'bin':>16s} {'rocks':>6s} {'med |z|':>8s} {'<=1 sig':>8s} {'<=2 sig':>8s} {'local<=2':>8s} "
             f"{'med sigma m':>12s} {'med error m':>12s} {'larger':>7s}"]
    for b in s["bins"]:
        lines.append(f"{b['bin']:>16s} {b['n']:6d} {b['median_abs_z']:8.2f} {b['within_1sigma']:8.0%} "
                     f"{b['within_2sigma']:8.0%} {b['local_within_2sigma']:8.0%} "
                     f"{b['median_sigma_m']:12.3f} {b['median_error_m']:12.3f} "
                     f"{b['larger_than_true']:7.0%}")
    return "\n".join(lines)


def _seed_range(text: str) -> list:
    lo, hi = (int(v) for v in text.split("-"))
    return list(range(lo, hi + 1))


def perceive_worlds(seeds: list, rule: SigmaRule, camera: CameraOptions) -> tuple:
    """(rows of every perceived rock, seen-free true rock per capture set) over ``seeds``, densities spread evenly
    over 0.05-0.20."""
    rows, surprises = [], []
    for i, (seed, density) in enumerate(zip(seeds, np.linspace(0.05, 0.20, len(seeds)))):
        r, s = rock_errors(seed, density, rule, camera)
        rows, surprises = rows + r, surprises + s
        print(f"  world {i + 1}/{len(seeds)}: {len(rows)} rocks", file=sys.stderr, flush=True)
    return rows, surprises


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=str, default="401-440", help="world seeds scored, a range a-b (default 401-440)")
    ap.add_argument("--fit", type=str, default=None,
                    help="also fit the rule's coefficients on these other world seeds (a range a-b) and score the "
                         "fitted rule on --seeds, which the fit never saw")
    ap.add_argument("--out", type=Path, default=None, help="write the rows and summary as JSON here")
    args = ap.parse_args()
    camera, rule = CameraOptions(), SigmaRule()
    t0 = time.perf_counter()
    rows, surprises = perceive_worlds(_seed_range(args.seeds), rule, camera)
    s = summarise(rows)
    seen_free = summarise_seen_free(surprises)
    print(report(s, f"seeds {args.seeds}, densities 0.05-0.20, the default SigmaRule "
                    f"{dict(zip(('floor', 'k_range', 'k_density', 'k_fit', 'k_visibility'), rule.coefficients.tolist()))}"))
    print(report_seen_free(seen_free))
    doc = {"seeds": args.seeds, "rule": rule.to_dict(), "summary": s, "seen_free": seen_free, "rows": rows}
    if args.fit:
        train, _ = perceive_worlds(_seed_range(args.fit), rule, camera)
        k = fit_coefficients(train, rule.coefficients)
        names = ("sigma_floor", "k_range", "k_density", "k_fit", "k_visibility")
        fitted = dict(zip(names, (float(v) for v in k)))
        print(f"\nfitted on seeds {args.fit} ({len(train)} rocks): "
              + ", ".join(f"{n} {v:.4g}" for n, v in fitted.items()))
        print(report(summarise(rescored(train, k)), f"the fitted rule on its own seeds {args.fit}"))
        held = summarise(rescored(rows, k))
        print(report(held, f"the fitted rule on held-out seeds {args.seeds}"))
        doc.update({"fit_seeds": args.fit, "fitted": fitted, "fitted_summary": held})
    print(f"({time.perf_counter() - t0:.0f} s)")
    if args.out:
        write_json_atomic(args.out, doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
