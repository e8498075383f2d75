"""The rover model in JAX: the same math as cpp/src/dynamics/rover_model.cpp
(nominal first-order velocity response + residual Phi(v)u + disturbance w,
classical RK4 with step dt), for SCP Jacobians. Parity-tested to 1e-9.

Shapes: x (5,) = [x, y, theta, v_x, omega]; u (2,) = [v_cmd, omega_cmd];
w (2,) = disturbance on (v_x_dot, omega_dot) in (m/s^2, rad/s^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.jax_config import jax
import jax.numpy as jnp
from jax import lax

from riskplan.dynamics.model_file import RoverModelFile
from riskplan.dynamics.network import phi_from_weights


@dataclass(frozen=True)
class JaxRover:
    """Constants of one model: rover parameters and the residual's weights."""

    tau_v: float
    tau_omega: float
    dt: float
    u_min: np.ndarray
    u_max: np.ndarray
    weights: tuple
    mean: np.ndarray
    std: np.ndarray
    output_scale: float

    @classmethod
    def from_model(cls, model: RoverModelFile, zero_residual: bool = False) -> "JaxRover":
        p = model.rover
        return cls(
            tau_v=p.tau_v, tau_omega=p.tau_omega, dt=p.dt,
            u_min=np.array([p.v_cmd_min, p.omega_cmd_min]), u_max=np.array([p.v_cmd_max, p.omega_cmd_max]),
            weights=() if zero_residual else tuple((jnp.asarray(W), jnp.asarray(b)) for W, b in model.weights),
            mean=np.asarray(model.mean), std=np.asarray(model.std), output_scale=model.output_scale,
        )

    def phi(self, v):
        if not self.weights:
            return jnp.zeros((2, 2))
        return phi_from_weights(self.weights, self.mean, self.std, self.output_scale, v)


def derivative(rover: JaxRover, x, u, w):
    v = x[3:5]
    d = rover.phi(v) @ u
    return jnp.stack([
        x[3] * jnp.cos(x[2]),
        x[3] * jnp.sin(x[2]),
        x[4],
        (u[0] - x[3]) / rover.tau_v + d[0] + w[0],
        (u[1] - x[4]) / rover.tau_omega + d[1] + w[1],
    ])


def step(rover: JaxRover, x, u, w):
    """One RK4 step of length rover.dt."""
    h = rover.dt
    k1 = derivative(rover, x, u, w)
    k2 = derivative(rover, x + 0.5 * h * k1, u, w)
    k3 = derivative(rover, x + 0.5 * h * k2, u, w)
    k4 = derivative(rover, x + h * k3, u, w)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rollout(rover: JaxRover, x0, controls, w):
    """One control per step, controls (n, 2); returns (n + 1, 5) with row 0 = x0."""
    def body(x, u):
        nx = step(rover, x, u, w)
        return nx, nx

    _, xs = lax.scan(body, x0, controls)
    return jnp.concatenate([x0[None, :], xs], axis=0)


def ensemble_rollout(rover: JaxRover):
    """jit(vmap) over disturbances: (x0 (5,), controls (n, 2), disturbances (M, 2)) -> (M, n + 1, 5)."""
    return jax.jit(jax.vmap(lambda x0, us, w: rollout(rover, x0, us, w), in_axes=(None, None, 0)))
