"""The packed SCP linearisation (riskplan.refine.linearize) against a plain
per-edge JAX twin: each edge rolled out alone for exactly n_k substeps
(riskplan.planning.edge_jax), differentiated with jax.jacfwd. Lane packing,
the reverse-mode risk gradients and the dummy edges must change nothing
(1e-9). Also the packing itself, and that trajectories of nearby sizes share
one compilation."""

from __future__ import annotations

import numpy as np
import pytest

import riskplan
from riskplan.dynamics import load_conformal, load_model
from riskplan.dynamics import model_jax as mj
from riskplan.jax_config import jax
from riskplan.planning import edge_jax as ej
from riskplan.planning import plan_aorrt
from riskplan.planning.control import DEFAULT_CONTROL
from riskplan.refine.linearize import edge_functions
from riskplan.refine.packing import EDGE_BUCKET, LANE_BUCKET, LENGTH_BUCKET, pack
from riskplan.risk import fields_jax as fj

import jax.numpy as jnp
from jax.scipy.special import logsumexp


@pytest.mark.parametrize("substeps", [[5], [20, 1, 19, 2, 7, 7, 7, 13], list(range(1, 30)), [4] * 17])
def test_packing_places_every_substep_once_and_restarts_each_edge(substeps):
    n = np.asarray(substeps)
    p = pack(n)
    assert p.length % LENGTH_BUCKET == 0 and p.length >= n.max()
    assert p.lanes % LANE_BUCKET == 0 and p.edges % EDGE_BUCKET == 0 and p.edges >= len(n)
    for k, nk in enumerate(n):
        lane, t = np.nonzero(p.edge == k)
        assert len(t) == nk and np.all(lane == lane[0]) and np.all(np.diff(t) == 1)  # contiguous in one lane
        assert p.first[lane[0], t[0]] and not np.any(p.first[lane[0], t[1:]])
        assert p.last[k] == lane[0] * p.length + t[-1]
    assert np.all(p.edge[p.edge >= len(n)] == p.edges)  # the rest are empty slots
    assert p.occupancy == pytest.approx(n.sum() / p.edge.size)


@pytest.mark.parametrize("bad", [[], [3, 0], [[1, 2]]])
def test_packing_rejects_bad_substeps(bad):
    with pytest.raises(ValueError, match="pack"):
        pack(bad)


def _twin(model, scenario, gains, beta, x, u, n, W, edges):
    """f, A, B, R, g^s, g^u of the given edges from edge_jax with jacfwd, each edge alone: no packing."""
    rover = mj.JaxRover.from_model(model)
    obs = fj.JaxObstacles.from_scenario(scenario)
    out = {k: [] for k in ("f", "A", "B", "R", "gs", "gu")}

    def edge(z, nk):
        ref, tracked = ej.track_ensemble(rover, gains, z[:5], z[5:], W, nk)
        rm = jax.vmap(jax.vmap(lambda p: fj.risk_map(obs, p)))(tracked[:, 1:, :2])
        return ref[-1], logsumexp(beta * rm, axis=1) / beta

    value = jax.jit(edge, static_argnums=1)
    jacobian = jax.jit(jax.jacfwd(edge), static_argnums=1)
    for k in edges:
        z = jnp.concatenate([jnp.asarray(x[k]), jnp.asarray(u[k])])
        (f, R), (df, dR) = value(z, int(n[k])), jacobian(z, int(n[k]))
        out["f"].append(f); out["A"].append(df[:, :5]); out["B"].append(df[:, 5:])
        out["R"].append(R); out["gs"].append(dR[:, :5]); out["gu"].append(dR[:, 5:])
    return {k: np.asarray(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def paper_start():
    s = riskplan.load_scenario("paper")
    p = plan_aorrt(s, max_iterations=1500, seed=3, risk_weight=5.0)
    assert p.has_solution
    return s, np.array(p.states), np.array(p.controls), np.asarray(p.substeps)


def test_packed_linearisation_equals_the_per_edge_twin(paper_start):
    s, x, u, n = paper_start
    model, W = load_model(), np.asarray(load_conformal().grid, dtype=float)
    gains, beta = DEFAULT_CONTROL, 50.0
    assert pack(n).lanes < len(n)  # edges really share lanes
    lin = edge_functions(model, s, gains, beta).linearize(x, u, n, W)
    # every edge of the shortest, the longest and one middle substep count (one twin compilation each),
    # which puts edges at the start, in the middle and at the end of lanes
    counts = sorted(set(n.tolist()))
    edges = [k for k in range(len(n)) if n[k] in (counts[0], counts[len(counts) // 2], counts[-1])]
    twin = _twin(model, s, gains, beta, x, u, n, W, edges)
    for name in twin:
        np.testing.assert_allclose(getattr(lin, name)[edges], twin[name], atol=1e-9, rtol=0, err_msg=name)
    # the clearance rows against the C++ core's signed distance, an independent implementation of the same field
    np.testing.assert_allclose(lin.h, s.sdf(x[:, :2]), atol=1e-12)
    ev = edge_functions(model, s, gains, beta).evaluate(x, u, n, W)
    np.testing.assert_allclose(ev.f, lin.f, atol=1e-12)
    np.testing.assert_allclose(ev.R, lin.R, atol=1e-12)


def test_nearby_sizes_share_one_compilation(paper_start):
    s, x, u, n = paper_start
    model, W = load_model(), np.asarray(load_conformal().grid, dtype=float)
    fns = edge_functions(model, s, DEFAULT_CONTROL, 50.0)
    full = fns.linearize(x, u, n, W)
    before = fns._linearize.compilations()
    K = len(u)
    drop = next(d for d in range(1, K) if pack(n[:K - d]).lanes == pack(n).lanes
                and pack(n[:K - d]).edges == pack(n).edges and pack(n[:K - d]).length == pack(n).length)
    short = fns.linearize(x[:K - drop + 1], u[:K - drop], n[:K - drop], W)
    assert fns._linearize.compilations() == before
    assert short.A.shape == (K - drop, 5, 5) and short.h.shape == (K - drop + 1,)
    np.testing.assert_allclose(short.f, full.f[:K - drop], atol=1e-12)  # edges are independent of each other
    np.testing.assert_allclose(short.gs, full.gs[:K - drop], atol=1e-12)


def test_linearize_rejects_mismatched_shapes(paper_start):
    s, x, u, n = paper_start
    fns = edge_functions(load_model(), s, DEFAULT_CONTROL, 50.0)
    with pytest.raises(ValueError, match="EdgeFunctions"):
        fns.linearize(x[:-1], u, n, np.asarray(load_conformal().grid))


def test_a_new_map_of_similar_size_shares_the_compilation(paper_start):
    """The obstacles are an argument of the compiled SCP functions (padded to bucketed groups): a map with
    moved and resized obstacles and different sigmas compiles nothing new, and its results are its own."""
    s, x, u, n = paper_start
    model, W = load_model(), np.asarray(load_conformal().grid, dtype=float)
    fns = edge_functions(model, s, DEFAULT_CONTROL, 50.0)
    first = fns.linearize(x, u, n, W)
    before = fns._linearize.compilations()
    d = s.to_dict()
    for i, o in enumerate(d["obstacles"]):
        o["sigma"] = 0.5 * o["sigma"] + 0.01 * i
        if "circle" in o:
            o["circle"]["center"] = [c + 0.3 for c in o["circle"]["center"]]
        else:
            o["polygon"] = [[px - 0.2, py + 0.1] for px, py in o["polygon"]]
    moved = riskplan.scenario_from_dict(d)
    other = edge_functions(model, moved, DEFAULT_CONTROL, 50.0)
    second = other.linearize(x, u, n, W)
    assert other._linearize is fns._linearize and fns._linearize.compilations() == before
    assert np.max(np.abs(second.h - first.h)) > 0.05 and np.max(np.abs(second.R - first.R)) > 1e-3
    f_twin = moved.sdf(x[:, :2])  # the C++ core's signed distance on the moved map
    np.testing.assert_allclose(second.h, f_twin, atol=1e-12)
