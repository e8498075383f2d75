"""Capture, perceive, and look again where the seen space ends, until it holds a route.

The loop a rover runs before it plans on a perceived map: perceive every
capture so far (:func:`~riskplan.perception.pipeline.perceive`, with the
space no capture saw as obstacles), and while the seen space holds no route
to the goal, drive to the next best view
(:func:`~riskplan.perception.next_view.next_best_view`) and capture from
there, at most ``max_views`` times. Each capture comes from ``capture``, a
callable that returns the cloud seen from a sensor origin: the rover's
stereo camera, or :func:`~riskplan.perception.simulate.simulate_cloud` in a
benchmark. New views keep the height of the first origin. Each point's
capture is passed on to the perception, so the unknown space weighs each
return by its own capture's range noise. Given the planner (``route``), the
loop also looks again where the planned route skims unknown space, as a
rover that drives a stretch, looks and replans.

The result is the perception of all captures together and the scenario it
gives (start and goal as asked: the map after exploring, to plan from the
start), with the view plan of each round; the last one says why the loop
stopped. Units: metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.perception.next_view import NextViewOptions, ViewPlan, next_best_view, route_view
from riskplan.perception.pipeline import PerceptionOptions, PerceptionResult, perceive, to_scenario_dict
from riskplan.scenario import scenario_from_dict


@dataclass(frozen=True)
class Exploration:
    perception: PerceptionResult    # of every capture together
    scenario: dict                  # the perceived scenario in the file format
    origins: np.ndarray             # (k, 3) m: the sensor origin of each capture, in order
    views: tuple                    # the ViewPlan of each round
    unknown: tuple                  # the UnknownRegion polygons of the scenario

    @property
    def route_seen(self) -> bool:
        """Whether the seen space holds a route to the goal (the last round's grid check)."""
        return self.views[-1].route_seen

    @property
    def views_taken(self) -> int:
        """Captures added to the given origins (each round but the last led to one)."""
        return len(self.views) - 1


def explore(capture, origins, name: str, start, goal, *, robot_radius: float, workspace,
            goal_tolerance: float = 0.25, max_views: int = 4, options: PerceptionOptions = PerceptionOptions(),
            view_options: NextViewOptions = NextViewOptions(), route=None) -> Exploration:
    """Perceive the captures from ``origins`` (k, 3) m, taking up to ``max_views`` more where the seen
    space ends (see the module docstring). ``capture(origin)``: the cloud (N, 3) m seen from origin (3,) m.
    start, goal: states (x, y, ... in metres); workspace: (width, height) m.

    ``route(scenario)``: the planner, returning its route (T, >= 2) m [x, y, ...] on a perceived
    :class:`~riskplan.scenario.Scenario`, or None where it finds none. Given, a seen route does not end the
    loop: while the planned route skims unknown space, the next capture is taken on it, before the skim
    (:func:`~riskplan.perception.next_view.route_view`), within the same ``max_views``."""
    if max_views < 0:
        raise ValueError(f"explore: max_views must be >= 0, got {max_views}")
    if not options.unknown.enabled:
        raise ValueError("explore: needs the unknown space (PerceptionOptions.unknown.enabled)")
    taken = [np.asarray(o, dtype=float) for o in np.atleast_2d(np.asarray(origins, dtype=float))]
    clouds = [np.asarray(capture(o), dtype=float) for o in taken]
    height = float(taken[0][2])
    views: list[ViewPlan] = []
    while True:
        result = perceive(np.concatenate(clouds), np.array(taken), options,
                          capture=np.concatenate([np.full(len(c), i) for i, c in enumerate(clouds)]))
        unknown = result.unknown_regions(workspace, start, goal, robot_radius)
        doc = to_scenario_dict(result, name, start, goal, robot_radius=robot_radius, workspace=list(workspace),
                               goal_tolerance=goal_tolerance, unknown=unknown)
        scenario = scenario_from_dict(doc, source=name)
        plan = next_best_view(result, scenario, view_options)
        if plan.view is None and plan.route_seen and route is not None and len(views) < max_views:
            path = route(scenario)
            if path is not None:
                plan = route_view(result, scenario, path, view_options)
        views.append(plan)
        if plan.view is None or len(views) > max_views:
            return Exploration(result, doc, np.array(taken), tuple(views), tuple(unknown))
        taken.append(np.array([plan.view[0], plan.view[1], height]))
        clouds.append(np.asarray(capture(taken[-1]), dtype=float))
