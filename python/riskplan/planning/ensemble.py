"""A plan's edges tracked under every disturbance of M, for inspection and
figures: the same closed-loop rollouts AO-RRT costs (C++ EdgeEvaluator).

    ensembles = edge_ensembles(problem, plan.states, plan.controls, plan.substeps)
    k = riskiest_edge(scenario, plan.dense, plan.substeps)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan import _core
from riskplan.planning.control import DEFAULT_CONTROL


@dataclass(frozen=True)
class EdgeEnsemble:
    """reference (n + 1, 5) nominal substeps; tracked (M, n + 1, 5) under each w in M; cvar (m s): the edge's
    CVaR of the RiskSDF violation; valid: the nominal reference stays in the free space."""

    reference: np.ndarray
    tracked: np.ndarray
    cvar: float
    valid: bool


def edge_ensembles(problem, states, controls, substeps, control=DEFAULT_CONTROL, alpha: float = 0.1) -> list:
    """One EdgeEnsemble per edge of knots states (K+1, 5), controls (K, 2), substeps (K,); ``control`` gives the
    tracking gains (default: the planners'), ``alpha`` the CVaR tail."""
    ev = _core.EdgeEvaluator(problem, control, alpha)
    out = []
    for x0, u, n in zip(np.asarray(states), np.asarray(controls), np.asarray(substeps, dtype=int)):
        ok, ref = ev.reference(x0, u, int(n))
        res = ev.track(ref, u, keep_states=True)
        out.append(EdgeEnsemble(np.asarray(ref), np.asarray(res.tracked).reshape(-1, int(n) + 1, 5), float(res.cvar),
                                bool(ok)))
    return out


def riskiest_edge(scenario, dense, substeps) -> int:
    """Index of the edge whose nominal substeps reach the highest RiskMap value."""
    k_of = np.repeat(np.arange(len(substeps)), np.asarray(substeps, dtype=int))
    risk = scenario.risk_map(np.asarray(dense)[1:, 1:3])
    return int(k_of[int(np.argmax(risk))])
