"""One AO-RRT edge in JAX: the nominal reference and its closed-loop Kanayama
tracking under every disturbance of M. The same math as
cpp/src/planning/edge_evaluator.cpp (parity-tested), written with lax.scan
over substeps and vmap over M so SCP can differentiate through it.

Shapes: x0 (5,), u (2,), disturbances (M, 2); n substeps (static).
"""

from __future__ import annotations

from riskplan.jax_config import jax
import jax.numpy as jnp
from jax import lax

from riskplan.dynamics import model_jax as mj
from riskplan import _core
from riskplan.planning.tracking import kanayama_command

__all__ = ["JaxEdge", "reference", "track", "track_ensemble"]


def reference(rover: mj.JaxRover, x0, u, n: int):
    """Held control u for n substeps under w = 0: (n + 1, 5)."""
    return mj.rollout(rover, x0, jnp.broadcast_to(u, (n, 2)), jnp.zeros(2))


def track(rover: mj.JaxRover, gains: _core.ControlOptions, ref, u, w):
    """Tracked states (n + 1, 5) under one disturbance w (2,)."""
    def body(x, r):
        cmd = jnp.clip(kanayama_command(gains, x, r, u, jnp), rover.u_min, rover.u_max)
        nx = mj.step(rover, x, cmd, w)
        return nx, nx

    _, xs = lax.scan(body, ref[0], ref[:-1])
    return jnp.concatenate([ref[:1], xs], axis=0)


def track_ensemble(rover: mj.JaxRover, gains: _core.ControlOptions, x0, u, disturbances, n: int):
    """(reference (n + 1, 5), tracked (M, n + 1, 5))."""
    ref = reference(rover, x0, u, n)
    return ref, jax.vmap(lambda w: track(rover, gains, ref, u, w))(disturbances)


class JaxEdge:
    """Jitted reference and ensemble tracking for one model and gains,
    compiled once per substep count n (static) and cached by JAX."""

    def __init__(self, rover: mj.JaxRover, gains: _core.ControlOptions = _core.ControlOptions()):
        self.rover, self.gains = rover, gains
        self.reference = jax.jit(lambda x0, u, n: reference(rover, x0, u, n), static_argnums=2)
        self.track_ensemble = jax.jit(lambda x0, u, disturbances, n: track_ensemble(rover, gains, x0, u, disturbances, n),
                                      static_argnums=3)
