"""AO-RRT that replans: one tree kept across map updates and a moving start.

    replanner = Replanner(scenario, aorrt_options(max_iterations=2000))
    plan = replanner.plan(12000)                 # a first plan, a fresh tree of 12 000 iterations
    replanner.advance(state, time_s)             # the rover committed time_s s of the plan, ending at state
    replanner.update(perceived_scenario)         # new obstacles for the kept tree
    plan = replanner.plan(2000)                  # 2 000 more iterations from the kept tree

The tree lives in the C++ planner (``riskplan._core.AoRrtPlanner``: advance,
update_obstacles and seed; the header of ``cpp/include/riskplan/planning/aorrt.hpp``
states what is kept, dropped and re-costed, and the invariant the costs keep).
Each :meth:`Replanner.plan` returns a frozen :class:`~riskplan.planning.aorrt.AoRrtPlan`
whose metrics are built on the planner's current map and start, and whose
``stats`` say how many nodes the replans kept, dropped, re-checked and re-costed.
The scenario given to :meth:`update` must keep the workspace, rover and goal;
its start is ignored (the tree's root is the rover's). Units: metres, seconds,
radians.
"""

from __future__ import annotations

import numpy as np

from riskplan import _core
from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.errors import RiskplanError
from riskplan.planning.aorrt import AoRrtPlan, aorrt_options, aorrt_plan
from riskplan.planning.problem import build_problem
from riskplan.scenario.model import Scenario


class Replanner:
    """One scenario's AO-RRT tree, kept across :meth:`advance`, :meth:`update` and :meth:`seed` (module docstring)."""

    def __init__(self, scenario: Scenario, options: "_core.AoRrtOptions | None" = None,
                 model: RoverModelFile | None = None, conformal: ConformalSet | None = None,
                 unknown: str = "obstacle"):
        self.model = model if model is not None else load_model()
        self.conformal = conformal if conformal is not None else load_conformal()
        self.options = options if options is not None else aorrt_options()
        self.scenario = scenario
        self.unknown = unknown  # riskplan.planning.problem.UNKNOWN_MODES: unseen space an obstacle, or a price
        self._planner = _core.AoRrtPlanner(build_problem(scenario, self.model, self.conformal, unknown),
                                           self.options)
        self.reports: list = []  # every advance / update / seed report, in order

    @property
    def start(self) -> np.ndarray:
        """(5,) the tree's root: the rover's state the plans start from."""
        return np.asarray(self._planner.problem.start)

    def plan(self, iterations: int | None = None, fresh: bool = False) -> AoRrtPlan:
        """Grow the kept tree by ``iterations`` (default: the options' max_iterations; the time limit stays a guard)
        and return its best plan; ``fresh`` starts a new tree from the root."""
        if iterations is not None:
            if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
                raise RiskplanError(f"Replanner.plan: iterations must be an integer >= 1, got {iterations!r}")
            self._planner.set_options(self.options.replace(max_iterations=int(iterations)))
        if fresh:
            self._planner.clear()
        return self._plan_of(self._planner.grow())

    def current(self) -> AoRrtPlan:
        """The tree's best plan now, without searching."""
        return self._plan_of(self._planner.result())

    def advance(self, state, time_s: float) -> dict:
        """The rover committed the first ``time_s`` s of the current plan and will be at ``state`` (5,): re-root
        the tree there (a report dict: kept, dropped, seeded, reconnected, ...)."""
        report = self._planner.advance(np.asarray(state, dtype=float), float(time_s))
        self.reports.append({"op": "advance", **report})
        return report

    def update(self, scenario: Scenario) -> dict:
        """New obstacles (the scenario's; workspace, rover and goal as before): the kept tree re-checked (and, with
        unseen space priced, every edge near a changed unknown region repriced)."""
        if not np.allclose(scenario.workspace, self.scenario.workspace) or \
                scenario.robot_radius != self.scenario.robot_radius or \
                not np.allclose(scenario.goal, self.scenario.goal):
            raise RiskplanError("Replanner.update: the scenario must keep the workspace, the rover radius and the "
                                "goal of the tree (plan a new Replanner for another problem)")
        if self.unknown == "priced":
            report = self._planner.update_obstacles(scenario.seen.field, scenario.unknown_shapes)
        else:
            report = self._planner.update_obstacles(scenario.field)
        self.scenario = scenario
        self.reports.append({"op": "update", **report})
        return report

    def set_guide(self, xy) -> None:
        """A guiding route of positions (P, 2) m (a grid route, riskplan.planning.grid_route): its states join the
        waypoint cache the search samples from (aorrt.hpp); an empty one removes it."""
        self._planner.set_guide(np.ascontiguousarray(np.asarray(xy, dtype=float).reshape(-1, 2)))

    def seed(self, controls, substeps) -> dict:
        """Replay a control path (K, 2), (K,) substeps from the root into the tree (a refined plan, say)."""
        report = self._planner.seed(np.asarray(controls, dtype=float), np.asarray(substeps, dtype=np.int32))
        self.reports.append({"op": "seed", **report})
        return report

    def _plan_of(self, r) -> AoRrtPlan:
        return aorrt_plan(r, self._planner.problem, self.options, self.conformal)


__all__ = ["Replanner"]
