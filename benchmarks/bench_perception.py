"""Perception throughput: time per million points of the whole pipeline
(ground fit, clustering, footprints, sigma, the seen rays for unknown space), on simulated clouds of growing
size (several merged captures of the boulders scenario), with and without
unknown space, side by side. Medians of repeats."""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import riskplan
from riskplan.perception import PerceptionOptions, StereoSensor, UnknownSpaceOptions, perceive, simulate_cloud


def _median_time(pts, origins, options, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = perceive(pts, origins, options)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), res


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    s = riskplan.load_scenario("boulders")
    off = PerceptionOptions(unknown=UnknownSpaceOptions(enabled=False))
    print(f"{'points':>10s} {'median s':>9s} {'s per Mpts':>11s} {'obstacles':>9s} {'without unknown s':>18s} "
          f"{'unknown space share':>20s}")
    for step, n_views in ((0.5, 1), (0.25, 1), (0.25, 2), (0.125, 2)):
        origins = np.array([[s.start[0], s.start[1], 0.6], [s.goal[0], s.goal[1], 0.6]][:n_views])
        pts = simulate_cloud(s, StereoSensor(azimuth_step_deg=step, elevation_step_deg=step), seed=0, origins=origins)
        t, res = _median_time(pts, origins, PerceptionOptions(), args.repeats)
        t_off, _ = _median_time(pts, origins, off, args.repeats)
        print(f"{len(pts):10d} {t:9.2f} {t / (len(pts) / 1e6):11.2f} {len(res.obstacles):9d} {t_off:18.2f} "
              f"{1 - t_off / t:20.0%}")


if __name__ == "__main__":
    main()
