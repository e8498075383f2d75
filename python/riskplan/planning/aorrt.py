"""Risk-aware AO-RRT from Python: one call, keyword options, numpy out.

    plan = riskplan.plan_aorrt(scenario, time_limit=2.0, risk_weight=5.0, seed=3)

The planning itself is C++ (``cpp/src/planning/aorrt.cpp``); it releases the
GIL and a Ctrl-C raises KeyboardInterrupt.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from riskplan import _core
from riskplan.arrays import frozen
from riskplan.dynamics import ConformalSet, RoverModelFile, load_conformal, load_model
from riskplan.errors import RiskplanError
from riskplan.planning.metrics import stage_metrics
from riskplan.planning.problem import build_problem
from riskplan.planning.trajectory import HasTrajectory, Trajectory
from riskplan.scenario.model import Scenario


def aorrt_options(**overrides) -> "_core.AoRrtOptions":
    """AO-RRT options with the documented defaults (see ``_core.AoRrtOptions.fields()``); ``control`` may be a
    ``_core.ControlOptions`` or a dict of its fields."""
    try:
        return _core.AoRrtOptions(**overrides)
    except (ValueError, TypeError, RuntimeError) as e:
        raise RiskplanError(_option_problem(overrides) or str(e)) from None


def _option_problem(overrides: dict) -> str:
    """A readable reason for a value pybind11 could not convert (a negative seed, a float iteration count,
    a number past the field's integer type), or "" to keep the C++ message."""
    defaults = _core.AoRrtOptions()
    for key, value in overrides.items():
        if not hasattr(defaults, key):
            continue
        default = getattr(defaults, key)
        if isinstance(default, bool) or not isinstance(default, int):
            continue
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            return f"AO-RRT option {key}: must be an integer, got {value!r}"
        if value < 0:
            return f"AO-RRT option {key}: must be >= 0, got {value}"
        try:
            _core.AoRrtOptions(**{key: value})
        except (TypeError, RuntimeError):  # pybind11's cast failure
            return f"AO-RRT option {key}: {value} is too large"
        except ValueError:
            continue
    return ""


@dataclass(frozen=True)
class AoRrtPlan(HasTrajectory):
    """A frozen AO-RRT result.

    status: "solved", "no_solution" or "cancelled"; has_solution. trajectory
    (riskplan.planning.trajectory.Trajectory: states (K+1, 5), controls (K, 2),
    durations (K,) s, substeps (K,), dense (N, 6), also read as the plan's own
    attributes), edge_cvar (K,) m s, edge_cost (K,), cost (total), trace (T, 3)
    [time s, iteration, best cost], growth (G, 3) [nodes, iterations, search
    time s] each time the tree reaches a multiple of 1000 nodes, stats and
    timings dicts, metrics (read-only: riskplan.planning.metrics.stage_metrics
    plus ``cost``), options used.
    """

    status: str
    has_solution: bool
    cost: float
    trajectory: Trajectory
    edge_cvar: np.ndarray
    edge_cost: np.ndarray
    trace: np.ndarray
    growth: np.ndarray
    stats: dict
    timings: dict
    metrics: MappingProxyType
    options: dict = field(repr=False)


def plan_aorrt(scenario: Scenario, model: RoverModelFile | None = None, conformal: ConformalSet | None = None,
               options: "_core.AoRrtOptions | None" = None, return_planner: bool = False,
               problem: "_core.PlanningProblem | None" = None, **overrides):
    """Plan with risk-aware AO-RRT. Keyword overrides set AoRrtOptions fields. ``problem``: the scenario's
    planning problem when the caller built it already (build_problem(scenario, model, conformal))."""
    if options is not None and overrides:
        raise RiskplanError("give either options= or keyword overrides, not both")
    opts = options if options is not None else aorrt_options(**overrides)
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    problem = problem if problem is not None else build_problem(scenario, model, conformal)
    planner = _core.AoRrtPlanner(problem, opts)
    plan = aorrt_plan(planner.plan(), problem, opts, conformal)
    return (plan, planner, problem) if return_planner else plan


def aorrt_plan(r: "_core.AoRrtResult", problem: "_core.PlanningProblem", opts: "_core.AoRrtOptions",
               conformal: ConformalSet) -> AoRrtPlan:
    """The frozen AoRrtPlan of a C++ planner result, its metrics built once (stage_metrics)."""
    trajectory = Trajectory.of(r.states, r.controls, r.durations, r.substeps, r.dense)
    metrics = {}
    if r.has_solution:
        # a risk-aware search tracked every edge at its own alpha and gains, the scale the metrics report; a
        # risk-neutral one skips the ensemble, so its plan is scored after the fact
        metrics = stage_metrics(problem, trajectory, opts, r.timings["total_s"], conformal.tracking_spread(),
                                edge_cvar=r.edge_cvar if opts.risk_weight > 0 else None,
                                extra={"cost": float(r.cost)})
        if problem.unknown_regions:  # priced unseen space: the metres the route crosses (never counted as risk)
            metrics["unknown_m"] = float(problem.unknown_length(np.ascontiguousarray(r.dense[:, 1:3])))
    return AoRrtPlan(
        status=r.status, has_solution=r.has_solution, cost=float(r.cost), trajectory=trajectory,
        edge_cvar=frozen(r.edge_cvar), edge_cost=frozen(r.edge_cost), trace=frozen(r.trace),
        growth=frozen(r.growth), stats=dict(r.stats), timings=dict(r.timings), metrics=MappingProxyType(metrics),
        options=opts.to_dict(),
    )
