"""JAX pieces of the SCP, in one compiled call per iteration: the true
one-edge rollouts f_edge and their Jacobians A_k, B_k; the aggregated tracked
risks R_{k,m} (paper eq. 6) and their exact gradients g^s, g^u; the true SDF
h and its spatial gradient at the knots. Float64.

How the work is laid out (each choice measured, see benchmarks/README.md):

- Edges are lane-packed (:mod:`riskplan.refine.packing`): a lane runs several
  edges back to back, restarting at each edge's start knot, so no substep is
  computed past an edge's own n_k.
- f_edge and A, B come from one forward-mode pass over the packed reference
  rollouts, seeded with the 7 unit directions of (x_k, u_k) on every edge at
  once (the restarts keep the edges apart). The same pass gives the tangents
  of every reference state, which the risk gradients need.
- Each R_{k,m} is a scalar of 7 inputs: its gradient is one reverse-mode pass
  (vjp) of the tracked rollout under w_m, with the reference states as inputs,
  chained with the reference tangents. One vjp per disturbance serves every
  edge, because edge k's risk depends on edge k's inputs only.
- With ``StepModel.active_gradients`` = a > 0 (off by default), the R_{k,m} of
  every disturbance come from one forward pass, and only each edge's a
  riskiest disturbances get a vjp (a passes, each slot tracked under its own
  edge's disturbance of that rank): the CVaR at alpha M <= 1 is the maximum,
  so the epigraph rows that bind are those; the others' gradients are 0. It
  halves the Jacobian time, but a row without a gradient that comes to bind
  misleads the step (docs/scp.md: J up to 14% higher), so it is not the default.
- The obstacles are an argument of the compiled functions, padded to bucketed
  group sizes (:meth:`riskplan.risk.fields_jax.JaxObstacles.padded`), so a new
  map compiles nothing when a map of similar size was compiled before (in this
  process, or in the persistent cache).

Shapes: x (K+1, 5), u (K, 2), n (K,) int, disturbances (M, 2).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from riskplan.jax_config import jax, scp_jit_options
import jax.numpy as jnp
from jax import lax

from riskplan.dynamics import model_jax as mj
from riskplan import _core
from riskplan.planning.tracking import kanayama_command
from riskplan.refine.aot import ExportedFunction
from riskplan.refine.packing import Packing, pack
from riskplan.risk import fields_jax as fj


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


def _segment_logsumexp(values, segments, count: int, beta: float):
    """(1/beta) log sum_i exp(beta v_i) per segment, shape (count,); empty segments give 0.
    The shift by the segment maximum is a constant for differentiation (exact gradients)."""
    top = lax.stop_gradient(jax.ops.segment_max(values, segments, num_segments=count))
    occupied = jnp.isfinite(top)
    top = jnp.where(occupied, top, 0.0)
    total = jax.ops.segment_sum(jnp.exp(beta * (values - top[segments])), segments, num_segments=count)
    return jnp.where(occupied, top + jnp.log(jnp.where(occupied, total, 1.0)) / beta, 0.0)


class _PackedEdgeMath:
    """The traced functions of :class:`EdgeFunctions` over packed lanes (riskplan.refine.packing): nominal and
    tracked rollouts, R_{k,m}, and the evaluation, linearisation and Hessian blocks built on them. The
    obstacles ``obs`` (a :class:`riskplan.risk.fields_jax.JaxObstacles` pytree) are an argument, not a
    constant, so one compilation serves every map with the same padded obstacle groups."""

    def __init__(self, rover: mj.JaxRover, gains: _core.ControlOptions, beta: float):
        self.rover, self.gains, self.beta = rover, gains, float(beta)
        self.lanes_reference = jax.vmap(self.reference)
        self.lanes_tracked = jax.vmap(self.tracked, in_axes=(0, 0, 0, 0, None))
        self.sdf_value_grad = jax.vmap(jax.value_and_grad(self.sdf, argnums=1), in_axes=(None, 0))
        self.sdf_hessian = jax.vmap(jax.hessian(self.sdf, argnums=1), in_axes=(None, 0))

    @staticmethod
    def sdf(obs, p):
        return fj.min_clearance(obs, p)

    def reference(self, start, control, first):
        """Packed nominal rollouts. start (L, 5), control (L, 2), first (L,) for one lane ->
        states before (L, 5) and after (L, 5) each substep."""
        rover, zero = self.rover, jnp.zeros(2)

        def body(c, inp):
            x0, u, f = inp
            x = jnp.where(f, x0, c)
            nx = mj.step(rover, x, u, zero)
            return nx, (x, nx)
        _, (before, after) = lax.scan(body, start[0], (start, control, first))
        return before, after

    def _tracked_step(self, c, x0, u, f, r, w):
        """One packed closed-loop substep from carry c (5,): restart at x0 where f, track r, disturbance w."""
        rover = self.rover
        x = jnp.where(f, x0, c)
        cmd = jnp.clip(kanayama_command(self.gains, x, r, u, jnp), rover.u_min, rover.u_max)
        nx = mj.step(rover, x, cmd, w)
        return nx, nx[:2]

    def tracked(self, start, control, first, ref, w):
        """Packed closed-loop rollouts under one w: positions after each substep (L, 2)."""
        _, pos = lax.scan(lambda c, inp: self._tracked_step(c, *inp, w), start[0], (start, control, first, ref))
        return pos

    def tracked_per_slot(self, start, control, first, ref, w):
        """Packed closed-loop rollouts, slot i under disturbance w[i] (L, 2): positions after each substep (L, 2)."""
        _, pos = lax.scan(lambda c, inp: self._tracked_step(c, *inp), start[0], (start, control, first, ref, w))
        return pos

    @staticmethod
    def gather(x, u, edge):
        """Per-slot start knots (lanes, length, 5) and controls (lanes, length, 2). Edge k starts at
        knot k; the empty slots' index (the edge count) takes the last knot and a zero control."""
        controls = jnp.concatenate([u, jnp.zeros((1, 2))], axis=0)
        return x[edge], controls[edge]

    def risks(self, obs, pos, edge, count):
        """R_{k} (count,) of one disturbance from its positions after each substep (lanes, length, 2)."""
        rm = jax.vmap(lambda p: fj.risk_map(obs, p))(pos.reshape(-1, 2))
        return _segment_logsumexp(rm, edge.reshape(-1), count + 1, self.beta)[:count]

    def ensemble_risks(self, obs, start, control, first, ref, edge, count, disturbances):
        """R (M, count): the risks of every disturbance's tracked rollouts."""
        return jax.vmap(lambda w: self.risks(obs, self.lanes_tracked(start, control, first, ref, w), edge, count))(
            disturbances)

    def evaluate(self, obs, x, u, edge, first, last, disturbances):
        count = u.shape[0]
        start, control = self.gather(x, u, edge)
        ref, after = self.lanes_reference(start, control, first)
        f = after.reshape(-1, 5)[last]
        R = self.ensemble_risks(obs, start, control, first, ref, edge, count, disturbances)
        return f, R.T, jax.vmap(self.sdf, in_axes=(None, 0))(obs, x[:, :2])

    def reference_tangents(self, start, control, first, last):
        """Forward mode over the packed reference rollouts, the 7 directions (x_k, u_k) seeded on every edge at
        once: the reference (lanes, length, 5), f (count, 5), [A B] (count, 5, 7) and the reference's tangents
        (lanes, length, 5, 7)."""
        seeds = jnp.eye(7)

        def ref_tangent(seed):
            dstart = jnp.broadcast_to(seed[:5], start.shape)
            dcontrol = jnp.broadcast_to(seed[5:], control.shape)
            return jax.jvp(lambda s, c: self.lanes_reference(s, c, first), (start, control), (dstart, dcontrol))

        (ref, after), (dref, dafter) = jax.vmap(ref_tangent, out_axes=(None, 0))(seeds)
        f = after.reshape(-1, 5)[last]
        AB = jnp.moveaxis(dafter.reshape(7, -1, 5)[:, last], 0, -1)
        return ref, f, AB, jnp.moveaxis(dref, 0, -1)

    def linearize(self, obs, x, u, edge, first, last, disturbances):
        count = u.shape[0]
        start, control = self.gather(x, u, edge)
        ref, f, AB, dref = self.reference_tangents(start, control, first, last)
        segments = edge.reshape(-1)

        def risk_and_gradient(w):
            R, pullback = jax.vjp(lambda s, c, r: self.risks(obs, self.lanes_tracked(s, c, first, r, w), edge, count),
                                  start, control, ref)
            gstart, gcontrol, gref = pullback(jnp.ones(count))
            per_slot = jnp.concatenate([gstart, gcontrol], axis=-1) + jnp.einsum("lti,ltij->ltj", gref, dref)
            g = jax.ops.segment_sum(per_slot.reshape(-1, 7), segments, num_segments=count + 1)[:count]
            return R, g

        R, g = jax.vmap(risk_and_gradient)(disturbances)  # (M, count), (M, count, 7)
        h, dh = self.sdf_value_grad(obs, x[:, :2])
        g = jnp.moveaxis(g, 0, 1)
        return f, AB[:, :, :5], AB[:, :, 5:], R.T, g[:, :, :5], g[:, :, 5:], h, dh

    def linearize_active(self, obs, x, u, edge, first, last, disturbances, top: int):
        """As :meth:`linearize`, with the risk gradients of each edge's ``top`` riskiest disturbances only (the
        others' rows of gs, gu are 0; every R_{k,m} is still exact): the CVaR of M samples at alpha M <= 1 is
        their maximum, so the epigraph's active rows are the riskiest ones. ``top`` reverse passes instead of M,
        one per rank, each slot tracked under its own edge's disturbance of that rank."""
        count = u.shape[0]
        M = disturbances.shape[0]
        start, control = self.gather(x, u, edge)
        ref, f, AB, dref = self.reference_tangents(start, control, first, last)
        segments = edge.reshape(-1)
        R = self.ensemble_risks(obs, start, control, first, ref, edge, count, disturbances)  # (M, count)
        ranks = jnp.argsort(-R, axis=0)[:top]                                             # (top, count)

        def rank_gradient(members):
            w_edge = jnp.concatenate([disturbances[members], jnp.zeros((1, 2))], axis=0)   # empty slots: w = 0
            w_slot = w_edge[edge]

            def risk_of(s, c, r):
                pos = jax.vmap(self.tracked_per_slot)(s, c, first, r, w_slot)
                return self.risks(obs, pos, edge, count)

            _, pullback = jax.vjp(risk_of, start, control, ref)
            gstart, gcontrol, gref = pullback(jnp.ones(count))
            per_slot = jnp.concatenate([gstart, gcontrol], axis=-1) + jnp.einsum("lti,ltij->ltj", gref, dref)
            return jax.ops.segment_sum(per_slot.reshape(-1, 7), segments, num_segments=count + 1)[:count]

        g_top = jax.vmap(rank_gradient)(ranks)                                              # (top, count, 7)
        edges = jnp.broadcast_to(jnp.arange(count), ranks.shape)
        g = jnp.zeros((M, count, 7)).at[ranks, edges].set(g_top)
        h, dh = self.sdf_value_grad(obs, x[:, :2])
        g = jnp.moveaxis(g, 0, 1)
        return f, AB[:, :, :5], AB[:, :, 5:], R.T, g[:, :, :5], g[:, :, 5:], h, dh

    def hessian_blocks(self, obs, x, u, edge, first, last, disturbances, lam_f, lam_R):
        """Per edge k, the 7x7 Hessian over (x_k, u_k) of lam_f[k] . f_edge + sum_m lam_R[k, m] R_{k,m}
        (count, 7, 7): forward-over-reverse products along the 7 unit directions, seeded on every
        edge at once (the edges' blocks do not interact)."""
        count = u.shape[0]

        def weighted(xx, uu):
            start, control = self.gather(xx, uu, edge)
            ref, after = self.lanes_reference(start, control, first)
            f = after.reshape(-1, 5)[last]
            R = self.ensemble_risks(obs, start, control, first, ref, edge, count, disturbances)
            return jnp.sum(lam_f * f) + jnp.sum(lam_R.T * R)

        return self._edge_blocks(weighted, x, u)

    def active_hessian_blocks(self, obs, x, u, edge, first, last, disturbances, lam_f, lam_R):
        """As :meth:`hessian_blocks`, with each edge's risk rows taken at its most-weighted disturbance:
        the Hessian of lam_f[k] . f_edge + (sum_m lam_R[k, m]) R_{k,m*_k}, m*_k = argmax_m lam_R[k, m]. Exact
        where one disturbance carries an edge's CVaR weight (the CVaR of M samples at alpha M <= 1 is their
        maximum); one tracked rollout per edge instead of M."""
        count = u.shape[0]
        active = jnp.argmax(lam_R, axis=1)  # (count,)
        weight = jnp.sum(lam_R, axis=1)
        w_edge = jnp.concatenate([disturbances[active], jnp.zeros((1, 2))], axis=0)  # the empty slots: w = 0
        w_slot = w_edge[edge]  # (lanes, length, 2)

        def weighted(xx, uu):
            start, control = self.gather(xx, uu, edge)
            ref, after = self.lanes_reference(start, control, first)
            f = after.reshape(-1, 5)[last]
            pos = jax.vmap(self.tracked_per_slot)(start, control, first, ref, w_slot)
            return jnp.sum(lam_f * f) + jnp.sum(weight * self.risks(obs, pos, edge, count))

        return self._edge_blocks(weighted, x, u)

    @staticmethod
    def _edge_blocks(weighted, x, u):
        """(count, 7, 7) per-edge Hessian blocks over (x_k, u_k) of a scalar ``weighted(x, u)`` that is a sum of
        per-edge terms: forward-over-reverse along the 7 unit directions, seeded on every edge at once (the
        edges' blocks do not interact)."""
        count = u.shape[0]
        gradient = jax.grad(weighted, argnums=(0, 1))

        def column(seed):
            dx = jnp.broadcast_to(seed[:5], x.shape)
            du = jnp.broadcast_to(seed[5:], u.shape)
            _, (hx, hu) = jax.jvp(gradient, (x, u), (dx, du))
            return jnp.concatenate([hx[:count], hu], axis=1)  # (count, 7): column of each edge's block

        return jnp.moveaxis(jax.vmap(column)(jnp.eye(7)), 0, -1)


class _Compiled:
    """The jitted functions of one model, gains and beta; obstacles are their first argument. JAX traces and
    compiles once per bucketed problem size and padded obstacle groups (riskplan.refine.packing,
    JaxObstacles.padded) and keeps the traced programs on disk (riskplan.refine.aot) and the executables in the
    persistent cache (riskplan.jax_cache), so a new process does neither again."""

    def __init__(self, rover: mj.JaxRover, gains: _core.ControlOptions, beta: float):
        math = _PackedEdgeMath(rover, gains, beta)
        options = scp_jit_options()
        key = _fingerprint(rover, (gains.k_x, gains.k_y, gains.k_theta), float(beta))  # what the traced code reads
        # each kept on disk ahead of time per argument signature (riskplan.refine.aot): no tracing in a new process
        self.evaluate = ExportedFunction("evaluate", math.evaluate, key, options)
        self.linearize = ExportedFunction("linearize", math.linearize, key, options)
        self.linearize_active = ExportedFunction("linearize_active", math.linearize_active, key, options)
        self.hessian_blocks = ExportedFunction("hessian_blocks", math.hessian_blocks, key, options)
        self.active_hessian_blocks = ExportedFunction("active_hessian_blocks", math.active_hessian_blocks, key,
                                                      options)
        self.sdf_hessian = ExportedFunction("sdf_hessian", math.sdf_hessian, key, options)


class EdgeFunctions:
    """Compiled linearisation and evaluation for one model, gains and beta, on one map's obstacles.

    The compiled code is shared by every map whose padded obstacle groups have the same sizes (see
    :func:`edge_functions`): a new map of a similar size, a perceived map at the next replan, compiles nothing.
    """

    def __init__(self, compiled: _Compiled, obstacles: fj.JaxObstacles, beta: float):
        self.beta = float(beta)
        self.obstacles = jax.device_put(obstacles)  # on the device once; no op-by-op dispatch (compiles)
        self._linearize = compiled.linearize
        self._linearize_active = compiled.linearize_active
        self._evaluate = compiled.evaluate
        self._hessian_blocks = compiled.hessian_blocks
        self._active_hessian_blocks = compiled.active_hessian_blocks
        self._sdf_hessian = compiled.sdf_hessian

    @staticmethod
    def _inputs(x, u, n):
        """Pad to the packing's edge count with one-substep dummy edges (repeated last knot, zero control)."""
        x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
        K = len(u)
        if x.shape != (K + 1, 5) or u.shape != (K, 2) or np.shape(n) != (K,):
            raise ValueError(f"EdgeFunctions: expected x (K+1, 5), u (K, 2), n (K,), got {x.shape}, {u.shape}, "
                             f"{np.shape(n)}")
        packing: Packing = pack(n)
        extra = packing.edges - K
        if extra:
            x = np.concatenate([x, np.repeat(x[-1:], extra, axis=0)])
            u = np.concatenate([u, np.zeros((extra, 2))])
        # numpy in, as the compiled functions take them: jnp.asarray would dispatch (and, in a new process,
        # compile) a conversion per argument
        return packing, (x, u, np.asarray(packing.edge), np.asarray(packing.first), np.asarray(packing.last))

    def linearize(self, xbar, ubar, n, disturbances, active: int = 0) -> Linearization:
        """f, A, B, R, the risk gradients and the SDF at (xbar, ubar); ``active`` > 0: the risk gradients of
        each edge's ``active`` riskiest disturbances only (:meth:`_PackedEdgeMath.linearize_active`)."""
        packing, args = self._inputs(xbar, ubar, n)
        K = packing.K
        W = np.asarray(disturbances, dtype=float)
        if 0 < active < W.shape[0]:
            out = [np.asarray(o) for o in self._linearize_active(self.obstacles, *args, W, top=int(active))]
        else:
            out = [np.asarray(o) for o in self._linearize(self.obstacles, *args, W)]
        f, A, B, R, gs, gu, h, dh = out
        return Linearization(f[:K], A[:K], B[:K], R[:K], gs[:K], gu[:K], h[:K + 1], dh[:K + 1])

    def hessian_blocks(self, x, u, n, disturbances, lam_f, lam_R, active_only: bool = False) -> np.ndarray:
        """(K, 7, 7): for each edge, the Hessian over (x_k, u_k) of lam_f[k] . f_edge(x_k, u_k)
        + sum_m lam_R[k, m] R_{k,m}(x_k, u_k); lam_f (K, 5), lam_R (K, M). For Ipopt's exact Hessian.
        ``active_only``: the risk rows at each edge's most-weighted disturbance only, with the edge's total
        weight (_PackedEdgeMath.active_hessian_blocks; for the SCP's curvature model)."""
        packing, args = self._inputs(x, u, n)
        K, extra = packing.K, packing.edges - packing.K
        lam_f = np.concatenate([np.asarray(lam_f, float), np.zeros((extra, 5))])
        lam_R = np.concatenate([np.asarray(lam_R, float), np.zeros((extra, np.shape(disturbances)[0]))])
        fn = self._active_hessian_blocks if active_only else self._hessian_blocks
        return np.asarray(fn(self.obstacles, *args, np.asarray(disturbances, dtype=float), lam_f, lam_R))[:K]

    def sdf_hessian(self, x) -> np.ndarray:
        """(K+1, 2, 2) Hessian of the true SDF h at the knots' positions (m^-1)."""
        return np.asarray(self._sdf_hessian(self.obstacles, np.asarray(x, float)[:, :2]))

    def evaluate(self, x, u, n, disturbances) -> Evaluation:
        packing, args = self._inputs(x, u, n)
        K = packing.K
        f, R, h = (np.asarray(o) for o in self._evaluate(self.obstacles, *args, np.asarray(disturbances, dtype=float)))
        return Evaluation(f[:K], R[:K], h[:K + 1])


_CACHE: "OrderedDict[str, _Compiled]" = OrderedDict()
_CACHE_SIZE = 8


def _fingerprint(*parts) -> str:
    """A digest of nested tuples/dataclasses of numbers and arrays: equal content, equal key."""
    digest = hashlib.sha256()

    def feed(value):
        if isinstance(value, (tuple, list)):
            digest.update(b"(%d" % len(value))
            for v in value:
                feed(v)
            digest.update(b")")
        elif value is None or isinstance(value, (str, bool, int, float)):
            digest.update(repr(value).encode())
        elif hasattr(value, "__dataclass_fields__"):
            digest.update(type(value).__name__.encode())
            feed(tuple(getattr(value, f) for f in value.__dataclass_fields__))
        else:
            a = np.asarray(value)
            digest.update(str((a.dtype.str, a.shape)).encode())
            digest.update(np.ascontiguousarray(a).tobytes())

    feed(parts)
    return digest.hexdigest()


def edge_functions(model, scenario, gains: _core.ControlOptions, beta: float) -> EdgeFunctions:
    """The compiled functions for this model, gains and beta, on this scenario's obstacles. Every call with
    the same model content (a model read twice from one file is the same model), gains and beta shares one
    set of jitted functions, and JAX compiles them once per process for each problem size and padded
    obstacle groups (JaxObstacles.padded: circles by 8, polygons by 4, vertices by 4). The last few are kept."""
    rover = mj.JaxRover.from_model(model)
    key = _fingerprint(rover, (gains.k_x, gains.k_y, gains.k_theta), float(beta))  # what the compiled code reads
    compiled = _CACHE.get(key)
    if compiled is None:
        compiled = _Compiled(rover, gains, beta)
        _CACHE[key] = compiled
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    _CACHE.move_to_end(key)
    return EdgeFunctions(compiled, fj.JaxObstacles.from_scenario(scenario).padded(), beta)
