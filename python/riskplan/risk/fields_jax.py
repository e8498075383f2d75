"""The uncertain-obstacle fields in JAX: the same math as the C++ core
(`cpp/src/geometry/shapes.cpp`, `cpp/src/risk/risk_fields.cpp`), written
once more so SCP can differentiate it. `tests/python/test_risk_fields.py`
holds the two equal to 1e-9.

All point functions take a position ``p`` of shape (2,) in metres; use
:func:`jax.vmap` (or the batched helpers) for (N, 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.jax_config import jax
import jax.numpy as jnp
from jax.scipy.stats import norm

from riskplan.scenario.model import CircleObstacle, Scenario


# Padding obstacles sit this far out (m): every distance to them is ~1e6 m, so exp(-d^2 / 2 sigma^2) is exactly 0.
_FAR = 1.0e6


def _round_up(value: int, bucket: int) -> int:
    return -(-int(value) // bucket) * bucket


def _unit_normals(v):
    """Outward unit normals (n, 2) of the edges v_i -> v_i+1 of a CCW polygon (n, 2)."""
    e = np.roll(v, -1, axis=-2) - v
    nrm = np.stack([e[..., 1], -e[..., 0]], axis=-1)
    return nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)


@dataclass(frozen=True)
class JaxObstacles:
    """Obstacle geometry as arrays, grouped so one batched expression
    evaluates every obstacle of a kind (few, wide operations: what XLA's CPU
    backend and reverse-mode differentiation want).

    ``circles`` is ``None`` or ``(centers (nc, 2), radii (nc,))``;
    ``polygons`` one ``(vertices (np, n, 2) CCW, outward unit normals (np, n, 2))``
    per vertex count n; ``order`` (n_obstacles,) gathers the concatenated
    per-group results [circles, polygons by group] back into file order;
    ``real`` (n_obstacles,) is False for the padding of :meth:`padded`.

    A pytree: compiled functions take it as an argument, so maps whose
    :meth:`padded` groups have the same sizes share one compilation.
    """

    circles: tuple | None
    polygons: tuple
    order: np.ndarray
    sigmas: np.ndarray  # (n_obstacles,) m, file order
    robot_radius: float  # m
    real: np.ndarray  # (n_obstacles,) bool

    @property
    def count(self) -> int:
        return len(self.sigmas)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> "JaxObstacles":
        circle_ids = [i for i, o in enumerate(scenario.obstacles) if isinstance(o, CircleObstacle)]
        circles = None
        if circle_ids:
            circles = (np.array([scenario.obstacles[i].center for i in circle_ids], dtype=float),
                       np.array([scenario.obstacles[i].radius for i in circle_ids], dtype=float))
        by_count: dict[int, list[int]] = {}
        for i, o in enumerate(scenario.obstacles):
            if not isinstance(o, CircleObstacle):
                by_count.setdefault(len(o.vertices), []).append(i)
        polygons, group_ids = [], list(circle_ids)
        for count in sorted(by_count):
            ids = by_count[count]
            v = np.array([np.asarray(scenario.obstacles[i].vertices, dtype=float) for i in ids])  # (np, n, 2)
            polygons.append((v, _unit_normals(v)))
            group_ids += ids
        order = np.argsort(np.asarray(group_ids, dtype=np.int64)) if group_ids else np.zeros(0, dtype=np.int64)
        sigmas = np.asarray(scenario.sigmas, dtype=float)
        return cls(circles, tuple(polygons), order, sigmas, float(scenario.robot_radius),
                   np.ones(len(sigmas), dtype=bool))

    def padded(self, circle_bucket: int = 8, polygon_bucket: int = 4, vertex_bucket: int = 4) -> "JaxObstacles":
        """The same fields, with the obstacle groups padded to bucketed sizes so that different maps share
        compiled code: the circles to a multiple of ``circle_bucket``; every polygon to a multiple of
        ``vertex_bucket`` vertices (its last vertex repeated: zero-length edges that keep the last edge's
        normal change no distance), each vertex-count group to a multiple of ``polygon_bucket`` polygons.
        Padding obstacles lie ~1e6 m away: their RiskMap term is exactly 0, and ``real`` keeps them out of the
        minima (min_clearance, risk_sdf), so every field is unchanged."""
        if min(circle_bucket, polygon_bucket, vertex_bucket) < 1:
            raise ValueError("JaxObstacles.padded: buckets must be >= 1")
        groups: dict[int, list] = {}  # padded vertex count -> [(vertices, normals, old concatenation index)]
        start = 0 if self.circles is None else len(self.circles[1])
        for v, nrm in self.polygons:
            nb = _round_up(v.shape[1], vertex_bucket)
            extra = nb - v.shape[1]
            v_pad = np.concatenate([v, np.repeat(v[:, -1:], extra, axis=1)], axis=1)
            # the repeated vertices' edges are zero; they keep the normal of the real edge into the last vertex
            n_pad = np.concatenate([nrm[:, :-1], np.repeat(nrm[:, -2:-1], extra, axis=1), nrm[:, -1:]], axis=1)
            for j in range(len(v)):
                groups.setdefault(nb, []).append((v_pad[j], n_pad[j], start + j))
            start += len(v)
        centers = np.zeros((0, 2)) if self.circles is None else self.circles[0]
        radii = np.zeros(0) if self.circles is None else self.circles[1]
        nc = _round_up(max(len(radii), 1), circle_bucket)  # always a circle group: maps without circles match too
        circles = (np.concatenate([centers, np.full((nc - len(radii), 2), _FAR)]),
                   np.concatenate([radii, np.zeros(nc - len(radii))]))
        new_index = {i: i for i in range(len(radii))}  # old concatenation index -> new; circles stay in front
        polygons, concat = [], nc
        for nb in sorted(groups):
            members = groups[nb]
            count = _round_up(len(members), polygon_bucket)
            angles = 2 * np.pi * np.arange(nb) / nb
            dummy = np.column_stack([_FAR + np.cos(angles), _FAR + np.sin(angles)])
            polygons.append((np.array([m[0] for m in members] + [dummy] * (count - len(members))),
                             np.array([m[1] for m in members] + [_unit_normals(dummy)] * (count - len(members)))))
            new_index.update({m[2]: concat + j for j, m in enumerate(members)})
            concat += count
        # file order: the real obstacles first, in their order, then every padding obstacle
        position = np.array([new_index[int(c)] for c in self.order], dtype=np.int64)
        padding = np.setdiff1d(np.arange(concat), position)
        order = np.concatenate([position, padding])
        sigmas = np.concatenate([self.sigmas, np.ones(len(padding))])
        real = np.concatenate([self.real, np.zeros(len(padding), dtype=bool)])
        return JaxObstacles(circles, tuple(polygons), order, sigmas, self.robot_radius, real)


jax.tree_util.register_dataclass(JaxObstacles, data_fields=["circles", "polygons", "order", "sigmas",
                                                            "robot_radius", "real"], meta_fields=[])


def polygon_sdf(vertices, normals, p):
    """Outside: distance to the nearest edge segment; inside: max signed line distance."""
    s = jnp.max(jnp.sum(normals * (p - vertices), axis=1))
    e = jnp.roll(vertices, -1, axis=0) - vertices
    ee = jnp.sum(e * e, axis=1)
    # a zero-length edge (JaxObstacles.padded) measures to its vertex: t = 0
    t = jnp.clip(jnp.sum(e * (p - vertices), axis=1) / jnp.where(ee > 0, ee, 1.0), 0.0, 1.0)
    delta = p - (vertices + t[:, None] * e)
    # Safe norm: the outside branch is only selected when every delta is non-zero.
    sq = jnp.sum(delta * delta, axis=1)
    outside = jnp.sqrt(jnp.min(jnp.where(s > 0, sq, 1.0)))
    return jnp.where(s > 0, outside, s)


def clearances(obs: JaxObstacles, p):
    """d_i(p) = sdf_i(p) - r for each obstacle, shape (n_obstacles,) (m), file order."""
    if obs.count == 0:
        return jnp.zeros((0,), dtype=p.dtype)
    parts = []
    if obs.circles is not None:
        centers, radii = obs.circles
        parts.append(jnp.sqrt(jnp.sum((p - centers) ** 2, axis=1)) - radii)
    for vertices, normals in obs.polygons:
        parts.append(jax.vmap(polygon_sdf, in_axes=(0, 0, None))(vertices, normals, p))
    d = parts[0] if len(parts) == 1 else jnp.concatenate(parts)
    return d[obs.order] - obs.robot_radius


def min_clearance(obs: JaxObstacles, p):
    d = clearances(obs, p)
    return jnp.min(jnp.where(obs.real, d, jnp.inf)) if obs.count else jnp.inf


def risk_map(obs: JaxObstacles, p):
    """RiskMap(p) = 1 - prod_i (1 - exp(-d_i^2 / 2 sigma_i^2))."""
    d = clearances(obs, p)
    r = jnp.exp(-d * d / (2.0 * jnp.asarray(obs.sigmas) ** 2))  # exactly 0 (and its gradient) for the padding
    return 1.0 - jnp.prod(1.0 - r)


def cvar_kappa(alpha):
    """kappa(alpha) = phi(Phi^{-1}(1 - alpha)) / alpha."""
    return norm.pdf(norm.ppf(1.0 - alpha)) / alpha


def risk_sdf(obs: JaxObstacles, p, alpha):
    """RiskSDF(p) = min_i (d_i(p) - kappa(alpha) sigma_i) (m)."""
    return jnp.min(jnp.where(obs.real, clearances(obs, p) - cvar_kappa(alpha) * jnp.asarray(obs.sigmas), jnp.inf))


def trajectory_risk(obs: JaxObstacles, knots):
    """R_traj over knot positions (K+1, 2), the start knot excluded."""
    r = jax.vmap(lambda q: risk_map(obs, q))(knots[1:, :2])
    return 1.0 - jnp.prod(1.0 - r)


def batched(fn, obs: JaxObstacles):
    """``fn(obs, p, *args)`` jitted and vmapped over an (N, 2) array of points."""
    return jax.jit(lambda points, *args: jax.vmap(lambda p: fn(obs, p, *args))(points))
