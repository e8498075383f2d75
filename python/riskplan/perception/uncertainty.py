"""Allocating each obstacle's boundary uncertainty sigma_i from what the data
says about its boundary. A documented rule, monotone (non-decreasing) in
each factor:

    sigma = sqrt( sigma_floor^2
                  + (k_range  * range^2)^2            stereo depth error grows with range^2
                  + (k_density / sqrt(density))^2     sparse returns locate the edge poorly
                  + (k_fit * fit_residual)^2          points scattered about the fitted footprint
                  + (k_visibility * (1 - coverage) * size)^2 )   unseen sides of the obstacle

range: distance from the sensor to the footprint centre (m); density: points
per m^2 of footprint area; fit_residual: RMS distance of the points to the
footprint boundary (m); coverage: the fraction of 16 bearing sectors around
the footprint centre that contain points (a stereo camera sees one side);
size: the footprint's circumradius (m). Defaults in :class:`SigmaRule`.

When the map is written as a scenario (:func:`riskplan.perception.pipeline.to_scenario_dict`,
where the plan's start is known), one more term joins in quadrature:

    (drift_per_m * distance)    the rover's localisation drift by the time it gets there

with distance the gap (m) from the start to the footprint. The planner and the
controller work in the rover's own frame, and the rover reaches an obstacle
only after driving at least that far, so its odometry has drifted relative to
the map by then: visual odometry on planetary rovers drifts by the order of
1-2% of the distance driven. The default 0.02 is that figure, not a value
fitted to any map; set it to your rover's measured drift.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.option_table import OptionTable, option
from riskplan.perception.rays import bearing_bin


@dataclass(frozen=True)
class SigmaRule(OptionTable):
    sigma_floor: float = option(0.02, "[0, inf)", "m", "the smallest sigma")
    k_range: float = option(0.004, "[0, inf)", "1/m", "range term k range^2 (stereo depth noise)")
    k_density: float = option(0.5, "[0, inf)", "m sqrt(points/m^2)", "sparse-points term k / sqrt(density)")
    k_fit: float = option(1.0, "[0, inf)", "-", "footprint-fit term k RMS misfit")
    k_visibility: float = option(0.5, "[0, inf)", "-", "unseen-sides term k (1 - coverage) size")
    sectors: int = option(16, "[1, 3600]", "-", "bearing sectors around a footprint for its coverage")
    drift_per_m: float = option(0.02, "[0, inf)", "-", "the rover's localisation drift per metre driven (visual "
                                                       "odometry's 1-2%): each sigma gets it times its distance from "
                                                       "the start, in quadrature; 0 for none")

    def with_drift(self, sigma: float, distance_m: float) -> float:
        """sigma (m) of an obstacle ``distance_m`` (m) from the plan's start, the localisation drift added."""
        return float(np.hypot(sigma, self.drift_per_m * max(0.0, float(distance_m))))

    def sigma(self, range_m: float, density: float, fit_residual: float, coverage: float, size: float) -> float:
        terms = [self.sigma_floor, self.k_range * range_m ** 2, self.k_density / np.sqrt(max(density, 1e-9)),
                 self.k_fit * fit_residual, self.k_visibility * (1.0 - np.clip(coverage, 0.0, 1.0)) * size]
        return float(np.sqrt(np.sum(np.square(terms))))

    def coverage(self, xy: np.ndarray, center: np.ndarray) -> float:
        bins = bearing_bin(np.arctan2(xy[:, 1] - center[1], xy[:, 0] - center[0]), self.sectors)
        return len(np.unique(bins)) / self.sectors
