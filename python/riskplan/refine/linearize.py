"""JAX pieces of the SCP: the true one-edge rollout f_edge and its Jacobians
A_k, B_k; the aggregated tracked risk R_{k,m} (paper eq. 6) and its exact
gradients g^s, g^u; the true SDF h and its spatial gradient. All vmapped
over edges k (and disturbances m), lax.scan over substeps, float64, compiled
once per problem size (K, n_max, M) and cached.

Edges keep AO-RRT's substep counts n_k; rollouts run n_max substeps with the
ones past n_k masked, so one compiled function serves every edge. The edge
count is padded up to a multiple of ``K_BUCKET``, and n_max to a multiple
of ``N_BUCKET``, with one-substep dummy
edges whose outputs are dropped, so trajectories of nearby lengths (the
seeds of an experiment) share one compilation; the padding costs at most
K_BUCKET - 1 extra edges of work.

Shapes: xbar (K+1, 5), ubar (K, 2), n (K,) int, W (M, 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.jax_config import jax
import jax.numpy as jnp
from jax import lax
from jax.scipy.special import logsumexp

from riskplan.dynamics import model_jax as mj
from riskplan.planning import edge_jax as ej
from riskplan.risk import fields_jax as fj


K_BUCKET = 8
N_BUCKET = 4


def substep_bucket(n_max: int) -> int:
    """The substep horizon compiled for a longest edge of n_max substeps: the next multiple of N_BUCKET, so
    plans whose longest edges differ by a few substeps share a compilation (extra substeps are masked)."""
    return -(-int(n_max) // N_BUCKET) * N_BUCKET


def _padded(xbar, ubar, n):
    """Pad K edges to the next multiple of K_BUCKET: repeated last knot, zero control, one substep."""
    K = len(ubar)
    extra = -K % K_BUCKET
    if extra == 0:
        return jnp.asarray(xbar), jnp.asarray(ubar), jnp.asarray(n), K
    xbar, ubar, n = np.asarray(xbar), np.asarray(ubar), np.asarray(n)
    xbar = np.concatenate([xbar, np.repeat(xbar[-1:], extra, axis=0)])
    ubar = np.concatenate([ubar, np.zeros((extra, 2))])
    n = np.concatenate([n, np.ones(extra, dtype=n.dtype)])
    return jnp.asarray(xbar), jnp.asarray(ubar), jnp.asarray(n), K


@dataclass(frozen=True)
class Linearization:
    f: np.ndarray       # (K, 5)   f_edge(xbar_k, ubar_k)
    A: np.ndarray       # (K, 5, 5)
    B: np.ndarray       # (K, 5, 2)
    R: np.ndarray       # (K, M)   R_{k,m}
    gs: np.ndarray      # (K, M, 5)
    gu: np.ndarray      # (K, M, 2)
    h: np.ndarray       # (K+1,)   true SDF (rover-disc clearance) at the knots, m
    dh: np.ndarray      # (K+1, 2) its gradient


@dataclass(frozen=True)
class Evaluation:
    f: np.ndarray  # (K, 5)
    R: np.ndarray  # (K, M)
    h: np.ndarray  # (K+1,)


class EdgeFunctions:
    """Compiled f_edge / risk / SDF functions for one model, obstacle set and n_max."""

    def __init__(self, rover: mj.JaxRover, obstacles: fj.JaxObstacles, gains: ej.TrackingGains, n_max: int,
                 beta: float):
        self.n_max = int(n_max)
        zero = jnp.zeros(2)
        steps = jnp.arange(self.n_max)

        def f_edge(x, u, n):
            def body(c, i):
                nx = mj.step(rover, c, u, zero)
                return jnp.where(i < n, nx, c), None
            return lax.scan(body, x, steps)[0]

        def reference(x, u, n):
            def body(c, i):
                nx = mj.step(rover, c, u, zero)
                nx = jnp.where(i < n, nx, c)
                return nx, nx
            _, xs = lax.scan(body, x, steps)
            return jnp.concatenate([x[None], xs], axis=0)  # (n_max + 1, 5)

        def risk_one(x, u, n, w, ref):
            def body(c, inp):
                i, r = inp
                cmd = jnp.clip(ej.kanayama(gains, c, r, u), rover.u_min, rover.u_max)
                nx = mj.step(rover, c, cmd, w)
                nx = jnp.where(i < n, nx, c)
                return nx, nx
            _, xs = lax.scan(body, x, (steps, ref[:-1]))
            rm = jax.vmap(lambda p: fj.risk_map(obstacles, p))(xs[:, :2])
            mask = (steps < n).astype(rm.dtype)
            return logsumexp(beta * rm, b=mask) / beta

        def risk_all(x, u, n, W):
            ref = reference(x, u, n)
            return jax.vmap(lambda w: risk_one(x, u, n, w, ref))(W)  # (M,)

        def with_value(fn):
            return lambda *a: (fn(*a), fn(*a))

        jac_f = jax.jacfwd(lambda x, u, n: (f_edge(x, u, n), f_edge(x, u, n)), argnums=(0, 1), has_aux=True)
        jac_r = jax.jacfwd(lambda x, u, n, W: (risk_all(x, u, n, W), risk_all(x, u, n, W)), argnums=(0, 1),
                           has_aux=True)
        sdf = lambda p: fj.min_clearance(obstacles, p)
        sdf_vg = jax.value_and_grad(sdf)

        @jax.jit
        def linearize(xbar, ubar, n, W):
            (A, B), f = jax.vmap(jac_f)(xbar[:-1], ubar, n)
            (gs, gu), R = jax.vmap(jac_r, in_axes=(0, 0, 0, None))(xbar[:-1], ubar, n, W)
            h, dh = jax.vmap(sdf_vg)(xbar[:, :2])
            return f, A, B, R, gs, gu, h, dh

        @jax.jit
        def evaluate(x, u, n, W):
            f = jax.vmap(f_edge)(x[:-1], u, n)
            R = jax.vmap(risk_all, in_axes=(0, 0, 0, None))(x[:-1], u, n, W)
            h = jax.vmap(sdf)(x[:, :2])
            return f, R, h

        self._linearize, self._evaluate = linearize, evaluate
        self.f_edge = jax.jit(f_edge)
        self.risk_all = jax.jit(risk_all)

    def linearize(self, xbar, ubar, n, W) -> Linearization:
        xp, up, np_, K = _padded(xbar, ubar, n)
        f, A, B, R, gs, gu, h, dh = self._linearize(xp, up, np_, jnp.asarray(W))
        edges = (f, A, B, R, gs, gu)
        return Linearization(*(np.asarray(o)[:K] for o in edges), np.asarray(h)[:K + 1], np.asarray(dh)[:K + 1])

    def evaluate(self, x, u, n, W) -> Evaluation:
        xp, up, np_, K = _padded(x, u, n)
        f, R, h = self._evaluate(xp, up, np_, jnp.asarray(W))
        return Evaluation(np.asarray(f)[:K], np.asarray(R)[:K], np.asarray(h)[:K + 1])


_CACHE: dict = {}


def edge_functions(model, scenario, gains: ej.TrackingGains, n_max: int, beta: float) -> EdgeFunctions:
    """Cached per (model, scenario, gains, n_max, beta): compile once per problem size."""
    key = (id(model), id(scenario), gains, int(n_max), float(beta))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is model and hit[1] is scenario:  # the entry keeps both alive
        return hit[2]
    fns = EdgeFunctions(mj.JaxRover.from_model(model), fj.JaxObstacles.from_scenario(scenario), gains, n_max, beta)
    _CACHE[key] = (model, scenario, fns)
    return fns
