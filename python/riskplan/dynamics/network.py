"""The residual network Phi: R^2 -> R^{2x2} in JAX, with its Lipschitz bound
certified by construction.

Each weight matrix is spectrally normalised in the forward pass,
W = V * min(1, c / ||V||_2) with the exact spectral norm (SVD, the matrices
are small), so ||W||_2 <= c per layer. tanh is 1-Lipschitz, so on the
normalised input z = (v - mean) / std the network is at most c^L-Lipschitz,
and in physical units

    ||vec Phi(v1) - vec Phi(v2)||_2 <= s * max_j(1/std_j) * prod_l ||W_l||_2 ||v1 - v2||_2

with s the output scale. The bound stored in the model file is recomputed
from the stored (already normalised) weights, and the C++ reader checks it.
The C++ forward pass is cpp/src/dynamics/residual_network.cpp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from riskplan.jax_config import jax
import jax.numpy as jnp


@dataclass(frozen=True)
class NetworkSpec:
    """Architecture: hidden widths, per-layer spectral cap c, output scale s."""

    hidden: tuple = (16, 16)
    layer_lipschitz: float = 2.0
    output_scale: float = 1.0


def init_params(key, spec: NetworkSpec):
    """Raw parameters [(V, b), ...] (before spectral normalisation)."""
    sizes = (2, *spec.hidden, 4)
    params = []
    for i in range(len(sizes) - 1):
        key, sub = jax.random.split(key)
        fan_in, fan_out = sizes[i], sizes[i + 1]
        V = jax.random.normal(sub, (fan_out, fan_in)) * jnp.sqrt(1.0 / fan_in)
        if i == len(sizes) - 2:
            V = V * 0.1  # start near the nominal model
        params.append((V, jnp.zeros((fan_out,))))
    return params


def normalised_weights(params, spec: NetworkSpec):
    """Effective weights [(W, b)] with ||W||_2 <= spec.layer_lipschitz."""
    out = []
    for V, b in params:
        spectral_norm = jnp.linalg.norm(V, ord=2)
        out.append((V * jnp.minimum(1.0, spec.layer_lipschitz / spectral_norm), b))
    return out


def phi_from_weights(weights, mean, std, output_scale, v):
    """Phi(v) (2, 2) from effective weights; v = [v_x, omega] (2,)."""
    h = (v - mean) / std
    for i, (W, b) in enumerate(weights):
        h = W @ h + b
        if i + 1 < len(weights):
            h = jnp.tanh(h)
    return output_scale * h.reshape(2, 2)


def lipschitz_bound(weights, std, output_scale) -> float:
    """The certified bound in physical units (see the module docstring)."""
    L = abs(float(output_scale)) * float(np.max(1.0 / np.asarray(std)))
    for W, _ in weights:
        L *= float(np.linalg.norm(np.asarray(W), ord=2))
    return L
