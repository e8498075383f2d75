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


@dataclass(frozen=True)
class JaxObstacles:
    """Obstacle geometry as constant arrays, grouped so one batched expression
    evaluates every obstacle of a kind (few, wide operations: what XLA's CPU
    backend and reverse-mode differentiation want).

    ``circles`` is ``None`` or ``(centers (nc, 2), radii (nc,))``;
    ``polygons`` one ``(vertices (np, n, 2) CCW, outward unit normals (np, n, 2))``
    per vertex count n; ``order`` (n_obstacles,) gathers the concatenated
    per-group results [circles, polygons by group] back into file order.
    """

    circles: tuple | None
    polygons: tuple
    order: np.ndarray
    sigmas: np.ndarray  # (n_obstacles,) m, file order
    robot_radius: float  # m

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
            e = np.roll(v, -1, axis=1) - v
            nrm = np.stack([e[..., 1], -e[..., 0]], axis=-1)
            nrm = nrm / np.linalg.norm(nrm, axis=-1, keepdims=True)
            polygons.append((v, nrm))
            group_ids += ids
        order = np.argsort(np.asarray(group_ids, dtype=np.int64)) if group_ids else np.zeros(0, dtype=np.int64)
        return cls(circles, tuple(polygons), order, np.asarray(scenario.sigmas, dtype=float),
                   float(scenario.robot_radius))


def circle_sdf(center, radius, p):
    return jnp.linalg.norm(p - center) - radius


def polygon_sdf(vertices, normals, p):
    """Outside: distance to the nearest edge segment; inside: max signed line distance."""
    s = jnp.max(jnp.sum(normals * (p - vertices), axis=1))
    e = jnp.roll(vertices, -1, axis=0) - vertices
    t = jnp.clip(jnp.sum(e * (p - vertices), axis=1) / jnp.sum(e * e, axis=1), 0.0, 1.0)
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
    return jnp.min(d) if obs.count else jnp.inf


def risk_map(obs: JaxObstacles, p):
    """RiskMap(p) = 1 - prod_i (1 - exp(-d_i^2 / 2 sigma_i^2))."""
    d = clearances(obs, p)
    r = jnp.exp(-d * d / (2.0 * jnp.asarray(obs.sigmas) ** 2))
    return 1.0 - jnp.prod(1.0 - r)


def cvar_kappa(alpha):
    """kappa(alpha) = phi(Phi^{-1}(1 - alpha)) / alpha."""
    return norm.pdf(norm.ppf(1.0 - alpha)) / alpha


def risk_sdf(obs: JaxObstacles, p, alpha):
    """RiskSDF(p) = min_i (d_i(p) - kappa(alpha) sigma_i) (m)."""
    return jnp.min(clearances(obs, p) - cvar_kappa(alpha) * jnp.asarray(obs.sigmas))


def trajectory_risk(obs: JaxObstacles, knots):
    """R_traj over knot positions (K+1, 2), the start knot excluded."""
    r = jax.vmap(lambda q: risk_map(obs, q))(knots[1:, :2])
    return 1.0 - jnp.prod(1.0 - r)


def batched(fn, obs: JaxObstacles):
    """``fn(obs, p, *args)`` jitted and vmapped over an (N, 2) array of points."""
    return jax.jit(lambda points, *args: jax.vmap(lambda p: fn(obs, p, *args))(points))
