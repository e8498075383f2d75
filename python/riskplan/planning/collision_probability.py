"""The probability that a plan collides when the rover tracks it, without
Monte Carlo: ``metrics["collision_probability"]`` of every stage (AO-RRT,
SCP, Ipopt; riskplan_plan too).

It uses the model riskplan.evaluation.montecarlo validates against: each
obstacle boundary displaced once per run by N(0, sigma_i), and the rover
tracking the plan's dense reference with the Kanayama controller and
slip-adjusted feed-forward. The tracking deviation comes from the disturbance
that persists along a run, bounded by the conformal file's sustained set
(riskplan.dynamics.conformal; M's whole box for an older file). The rover is
tracked in closed loop on the learned model under each node of a grid over
that set, every obstacle's smallest clearance along the run taken, and the
probabilities averaged with Gaussian weights:

    P = sum_m weight_m (1 - prod_i Phi(c_{m,i} / sigma_i))

(C++ ``riskplan::planning::collisionProbability``, which ``riskplan_plan``
writes too; docs/validation.md shows how well it predicts the Monte Carlo.)
A few milliseconds per plan.

    p = collision_probability(scenario, plan.dense)
    p.probability, p.worst      # P, and P under the sustained set's worst node
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan import _core
from riskplan.arrays import frozen
from riskplan.dynamics import load_conformal, load_model
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.planning.problem import build_problem


@dataclass(frozen=True)
class CollisionProbabilityResult:
    """probability: P; worst: max_m P_m; window_s: the sustained set's window (0: M's box was used);
    nodes (M, 2) disturbances (m/s^2, rad/s^2); weights (M,); node_probability (M,); clearance (M, obstacles) m,
    the smallest clearance of the tracked rover disc to each obstacle under each node."""

    probability: float
    worst: float
    window_s: float
    nodes: np.ndarray
    weights: np.ndarray
    node_probability: np.ndarray
    clearance: np.ndarray


def collision_probability(scenario, dense, model=None, conformal=None,
                          control: "_core.ControlOptions" = DEFAULT_CONTROL,
                          problem: "_core.PlanningProblem | None" = None) -> CollisionProbabilityResult:
    """P(collision) of a dense plan (T, 6) [t, x, y, theta, v_x, omega], rows one model step apart; ``model`` and
    ``conformal`` default to the bundled ones, ``control`` gives the tracking gains (default: the planners');
    ``problem``, when given, is build_problem(scenario, model, conformal) already built."""
    model = model if model is not None else load_model()
    conformal = conformal if conformal is not None else load_conformal()
    spread = conformal.tracking_spread()
    problem = problem if problem is not None else build_problem(scenario, model, conformal)
    r = _core.collision_probability(problem, control, np.ascontiguousarray(dense, dtype=float), spread)
    return CollisionProbabilityResult(float(r.probability), float(r.worst), float(spread.window_s),
                                      frozen(np.asarray(r.nodes).T), frozen(r.weights), frozen(r.node_probability),
                                      frozen(r.clearance))


def collision_metrics(scenario, dense, model=None, conformal=None, control=DEFAULT_CONTROL, problem=None) -> dict:
    """The two metrics every stage reports: collision_probability and collision_probability_worst."""
    p = collision_probability(scenario, dense, model, conformal, control, problem)
    return {"collision_probability": p.probability, "collision_probability_worst": p.worst}
