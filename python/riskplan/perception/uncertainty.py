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
from riskplan.scenario.model import core_shape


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

    def with_drift_from(self, sigma: float, obstacle: dict, start_xy) -> float:
        """:meth:`with_drift` over the gap (m) from ``start_xy`` (2,) to ``obstacle`` (file format; 0 inside)."""
        gap = core_shape(obstacle).signed_distance(np.asarray(start_xy, dtype=float)[:2])
        return self.with_drift(sigma, max(0.0, gap))

    @property
    def coefficients(self) -> np.ndarray:
        """(5,) the coefficients of :meth:`terms`: sigma_floor, k_range, k_density, k_fit, k_visibility."""
        return np.array([self.sigma_floor, self.k_range, self.k_density, self.k_fit, self.k_visibility])

    @staticmethod
    def terms(range_m: float, density: float, fit_residual: float, coverage: float, size: float) -> np.ndarray:
        """(5,) the rule's terms with unit coefficients (module docstring): sigma^2 = sum (coefficients * terms)^2."""
        return np.array([1.0, range_m ** 2, 1.0 / np.sqrt(max(density, 1e-9)), fit_residual,
                         (1.0 - np.clip(coverage, 0.0, 1.0)) * size], dtype=float)

    def sigma(self, range_m: float, density: float, fit_residual: float, coverage: float, size: float) -> float:
        terms = self.coefficients * self.terms(range_m, density, fit_residual, coverage, size)
        return float(np.sqrt(np.sum(np.square(terms))))

    def coverage(self, xy: np.ndarray, center: np.ndarray) -> float:
        bins = bearing_bin(np.arctan2(xy[:, 1] - center[1], xy[:, 0] - center[0]), self.sectors)
        return len(np.unique(bins)) / self.sectors
