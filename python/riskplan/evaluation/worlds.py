"""One world drawn from a scenario's uncertain obstacles: what a sensor would see and the rover would drive in.

A scenario is a belief about the world: nominal boundaries, each with a boundary uncertainty sigma_i (m).
Monte Carlo validation (:func:`riskplan.evaluation.monte_carlo`) integrates over that belief, drawing every
obstacle's boundary displacement delta_i ~ N(0, sigma_i) afresh per run (its clearance becomes d_i - delta_i).
A perception benchmark needs one such world held fixed instead: the sensor must see the world the rover then
drives in, or the map it perceives cannot know where the boundary really is.

:func:`draw_displacements` draws one delta (n,) m, seeded; :func:`realized_world` builds that world's geometry
(each boundary moved outward by delta_i) for the cloud simulator; ``monte_carlo(..., displacement=delta)``
validates a plan in it, with the tracking noise as the only randomness left.

Shrinking stops at ``min_inradius`` (m): an obstacle keeps a core of at least that inradius, so the world
the sensor sees and the clearance d_i - delta_i the Monte Carlo checks describe the same rock.
"""

from __future__ import annotations

import numpy as np

from riskplan.scenario.loader import scenario_from_dict
from riskplan.scenario.model import CircleObstacle, Scenario
from riskplan.scenario.outline import grown_polygon, inradius, inset_polygon

MIN_INRADIUS = 0.02  # m: the smallest core an obstacle shrinks to


def checked_displacement(scenario: Scenario, displacement, where: str) -> np.ndarray:
    """One world's displacements as a float array (n,) m, or ValueError naming ``where``: the one check of
    :func:`realized_world` and ``monte_carlo(displacement=)``."""
    delta = np.asarray(displacement, dtype=float)
    if delta.shape != (len(scenario.obstacles),) or not np.all(np.isfinite(delta)):
        raise ValueError(f"{where}: displacement must be finite, shape ({len(scenario.obstacles)},), "
                         f"got shape {delta.shape}")
    return delta


def draw_displacements(scenario: Scenario, seed: int, min_inradius: float = MIN_INRADIUS) -> np.ndarray:
    """One world's boundary displacements delta (n,) m, delta_i ~ N(0, sigma_i) as the Monte Carlo draws them
    (outward positive), clipped below so that every obstacle keeps ``min_inradius`` (m) of its core."""
    if not min_inradius >= 0:
        raise ValueError(f"draw_displacements: min_inradius must be >= 0 m, got {min_inradius}")
    rng = np.random.default_rng(seed)
    delta = rng.normal(0.0, 1.0, len(scenario.obstacles)) * scenario.sigmas
    floor = np.array([min(0.0, min_inradius - inradius(o)) for o in scenario.obstacles])
    return np.maximum(delta, floor) if len(delta) else delta


def realized_world(scenario: Scenario, displacement) -> Scenario:
    """The scenario with every obstacle's boundary moved outward by displacement[i] (m; negative moves it in):
    circles change their radius, polygons are inset exactly or offset with rounded (circumscribed) corners.
    Sigmas are kept, so the result is still a valid scenario (validated as a file would be); the cloud simulator
    reads only its geometry."""
    delta = checked_displacement(scenario, displacement, "realized_world")
    doc = scenario.to_dict()
    doc["name"] = f"{scenario.name}-world"
    doc["description"] = f"one world drawn from {scenario.name}: every boundary displaced by its delta_i"
    for o, d, out in zip(scenario.obstacles, delta, doc["obstacles"]):
        if d < 0 and not -d < inradius(o):
            raise ValueError(f"realized_world: displacement {d:g} m removes an obstacle of inradius {inradius(o):g} m")
        if isinstance(o, CircleObstacle):
            out["circle"]["radius"] = float(o.radius + d)
        elif d != 0:
            v = np.asarray(o.vertices, dtype=float)
            out["polygon"] = (grown_polygon(v, d) if d > 0 else inset_polygon(v, -d)).tolist()
    return scenario_from_dict(doc, source=f"{scenario.source} (one world)")
