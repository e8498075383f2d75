"""The optimistic route: what unseen space costs a route, and what the optimism cost the drive.

A drive plans through space no capture saw (the freespace assumption, LaValle's *Planning Algorithms* §12.3.1;
nav2's ``allow_unknown``; FASTER's route through free ∪ unknown space) and commits only seen-free space
(riskplan.driving.commitment's point R). Unseen space is priced, never forbidden and never counted as risk:

    unknown_cost_per_m = rho * unknown_detour_m * time_weight / v_max        (AO-RRT cost per metre)

where ``rho`` is the prior fraction of unseen ground covered by rock (DrivePlanning.rock_cover; by default the
map's own estimate, :func:`rock_cover`): a metre of unseen route meets rock with probability about rho, and
finding rock there costs a detour of ``unknown_detour_m`` metres at the rover's top speed, at AO-RRT's time
weight. Charging the same prior to the risk budget would forbid almost every route: at rho = 0.15 a 5 m unseen
stretch is clear about (1 - 0.15)^(5 / 0.25) = 4% of the time (rocks a quarter of a metre apart), and the
budget is 1%.

Units: metres, seconds; rock cover is a fraction of area.
"""

from __future__ import annotations

import numpy as np

#: the rock cover a map's estimate never goes below or above (fraction of area): a map that has seen almost no
#: ground says little, and a prior past one half leaves no route to price
ROCK_COVER_RANGE = (0.02, 0.5)


def _area(obstacle) -> float:
    if hasattr(obstacle, "radius"):
        return float(np.pi * obstacle.radius ** 2)
    v = np.asarray(obstacle.vertices, dtype=float)
    return float(0.5 * abs(np.dot(v[:, 0], np.roll(v[:, 1], -1)) - np.dot(v[:, 1], np.roll(v[:, 0], -1))))


def seen_area_m2(scenario) -> float:
    """m^2 of the workspace no unknown polygon covers (what the captures have seen)."""
    width, height = (float(v) for v in scenario.workspace)
    return width * height - sum(_area(o) for o in scenario.obstacles if o.kind == "unknown")


def rock_cover(scenario) -> float:
    """The map's own estimate of rock cover: the seen rocks' area over the seen area (the workspace less the
    unknown polygons), clipped to ROCK_COVER_RANGE."""
    rocks = sum(_area(o) for o in scenario.obstacles if o.kind != "unknown")
    return float(np.clip(rocks / max(seen_area_m2(scenario), 1e-9), *ROCK_COVER_RANGE))


def unknown_cost_per_m(planning, scenario, v_max: float, time_weight: float) -> float:
    """AO-RRT's price of a metre of route in unseen space (module docstring): ``planning`` a DrivePlanning,
    ``scenario`` the map of the moment (for the estimate when ``planning.rock_cover`` < 0), ``v_max`` m/s the
    rover's top speed, ``time_weight`` 1/s AO-RRT's."""
    rho = planning.rock_cover if planning.rock_cover >= 0 else rock_cover(scenario)
    return float(rho * planning.unknown_detour_m * time_weight / max(abs(v_max), 1e-9))


def blocked_prior(rho: float, unknown_m: float, robot_radius: float) -> float:
    """The prior's chance that ``unknown_m`` m of unseen route holds rock somewhere: the swept strip, one rover
    diameter wide, as unknown_m / (2 r) cells each rock with probability ``rho``."""
    return float(1.0 - (1.0 - rho) ** (max(unknown_m, 0.0) / (2.0 * robot_radius)))


__all__ = ["ROCK_COVER_RANGE", "blocked_prior", "rock_cover", "seen_area_m2", "unknown_cost_per_m"]
