"""RiskMap / RiskSDF throughput: the C++ core against the JAX twin (jit +
vmap, CPU), on the bundled paper scenario. Medians of repeated runs; the
ratio is what to read."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from timing import median_time  # noqa: E402

import riskplan
from riskplan.risk import fields_jax as fj




def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    s = riskplan.load_scenario("paper")
    pts = np.random.default_rng(args.seed).uniform(0, 1, (args.points, 2)) * s.workspace
    obs = fj.JaxObstacles.from_scenario(s)
    jax_risk = fj.batched(fj.risk_map, obs)
    jax_sdf = fj.batched(fj.risk_sdf, obs)
    jax_risk(pts).block_until_ready()
    jax_sdf(pts, 0.05).block_until_ready()

    rows = [
        ("risk_map", lambda: s.risk_map(pts), lambda: jax_risk(pts).block_until_ready()),
        ("risk_sdf", lambda: s.risk_sdf(pts, 0.05), lambda: jax_sdf(pts, 0.05).block_until_ready()),
    ]
    print(f"{args.points} points, {len(s.obstacles)} obstacles, median of {args.repeats}")
    print(f"{'field':10s} {'C++ Mpts/s':>11s} {'JAX Mpts/s':>11s} {'C++/JAX':>8s}")
    for name, cpp, jx in rows:
        tc, tj = median_time(cpp, args.repeats), median_time(jx, args.repeats)
        print(f"{name:10s} {args.points / tc / 1e6:11.2f} {args.points / tj / 1e6:11.2f} {tj / tc:8.2f}")


if __name__ == "__main__":
    main()
