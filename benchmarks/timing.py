"""Median wall time of repeated calls, for the benchmarks."""

from __future__ import annotations

import statistics
import time


def median_time(fn, repeats: int, inner: int = 1) -> float:
    """Median over `repeats` of the mean time (s) of `inner` calls of fn()."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t0) / inner)
    return statistics.median(times)
