"""Curvature for the SCP step (``RefineOptions.step.curvature = "bfgs"``): one exact
Hessian at the start, then block quasi-Newton updates.

The paper's subproblem (eqs. 7-8) is first order in the dynamics, the CVaR
rows and the SDF rows: the step sees none of their curvature, so the trust
region stays small and SCvx needs many iterations (benchmarks/README.md).
This module keeps, per edge k, a 7x7 positive semidefinite model H_k over
z_k = (x_k, u_k) of the Hessian of the Lagrangian's nonlinear rows,

    l_k(z_k) = -y_k . f_edge(z_k) + sum_m mu_{k,m} R_{k,m}(z_k) - lam_k h(p_k),

with the duals (y, mu, lam) of the last solved subproblem (Clarabel's
convention P z + q + A' dual = 0: the dynamics rows hold -A_k, -B_k, the CVaR
rows +g^s, +g^u, the SDF rows -grad h). The blocks are exact: l is a sum of
per-edge terms (the arc length, the only coupling, is already quadratic).

- **Exact blocks:** after the first subproblem (and every
  ``RefineOptions.step.curvature_refresh`` iterations, and after a reset), H_k is the
  exact Hessian of l_k at the current iterate (JAX forward-over-reverse), its risk rows at the edge's
  most-weighted disturbance (:meth:`EdgeFunctions.hessian_blocks` with
  ``active_only``: exact where one disturbance carries the edge's CVaR weight,
  as when alpha M <= 1, and about 1-2 linearisations of work instead of 7-10),
  its negative eigenvalues clipped to 0.
- **Updates:** after every step s_k = z_k' - z_k, accepted or not, the secant
  pair y_k = grad l_k(z_k') - grad l_k(z_k) (both with the new duals; the
  gradient needs only what one linearisation gives, so no JAX work) updates
  H_k by BFGS with Powell's damping, which keeps H_k positive definite where
  the pair has negative curvature. A block still at zero starts at
  (s'y / s's) I, the mean curvature along its step.
- **Safeguard:** a subproblem that fails with the curvature term is solved
  again without it and the model restarts from zero (``resets``).

The subproblem then minimises its objective plus sum_k 1/2 (z_k - zbar_k)' H_k
(z_k - zbar_k): the same fixed points (the term and its gradient vanish at
zbar), and SCvx's predicted reduction includes it. This changes the paper's
subproblem, so it is not the default (docs/scp.md has the measurements).

Shapes: K edges, M disturbances; blocks (K, 7, 7) over (x (5), u (2)).
"""

from __future__ import annotations

import numpy as np

BLOCK = 7  # (x_k (5), u_k (2))
_DAMPING = 0.2  # Powell: keep s'r >= 0.2 s'Hs
_MIN_STEP = 1e-12  # a block whose step is shorter than this (squared norm) is not updated


def lagrangian_gradient(lin, duals) -> np.ndarray:
    """(K, 7) gradient over (x_k, u_k) of l_k at the linearisation ``lin``'s point, with ``duals`` =
    (y (K, 5), mu (K, M), lam (K+1,)) from :meth:`ConvexSubproblem.row_duals`."""
    y, mu, lam = duals
    K = len(lin.A)
    grad = np.empty((K, BLOCK))
    grad[:, :5] = -np.einsum("kij,ki->kj", lin.A, y) + np.einsum("km,kmj->kj", mu, lin.gs)
    grad[:, 5:] = -np.einsum("kij,ki->kj", lin.B, y) + np.einsum("km,kmj->kj", mu, lin.gu)
    grad[:, :2] -= lam[:K, None] * lin.dh[:K]
    return grad


def exact_blocks(fns, x, u, n, disturbances, duals) -> np.ndarray:
    """(K, 7, 7) Hessian of l_k at (x, u), risk rows at each edge's most-weighted disturbance, projected
    onto the positive semidefinite cone (negative eigenvalues set to 0)."""
    y, mu, lam = duals
    K = len(u)
    H = np.array(fns.hessian_blocks(x, u, n, disturbances, -y, mu, active_only=True))
    H[:, :2, :2] -= lam[:K, None, None] * fns.sdf_hessian(x)[:K]
    w, V = np.linalg.eigh(0.5 * (H + np.swapaxes(H, 1, 2)))
    return np.einsum("kij,kj,klj->kil", V, np.maximum(w, 0.0), V)


class BlockBfgs:
    """The per-edge curvature model H (K, 7, 7), updated from secant pairs."""

    def __init__(self, K: int):
        self.H = np.zeros((K, BLOCK, BLOCK))
        self.updates = 0  # block updates made (for metrics)
        self.resets = 0   # restarts from zero after a failed subproblem

    def reset(self) -> None:
        self.H[:] = 0.0
        self.resets += 1

    def update(self, step: np.ndarray, secant: np.ndarray) -> None:
        """Damped BFGS on every block: ``step`` (K, 7) = z' - z, ``secant`` (K, 7) = grad l(z') - grad l(z)."""
        for k in range(len(self.H)):
            s, y = step[k], secant[k]
            ss = float(s @ s)
            if ss < _MIN_STEP:
                continue
            H = self.H[k]
            sy = float(s @ y)
            if not np.any(H):  # a block at zero: the mean curvature along s, or wait for a pair with some
                if sy <= 1e-12 * ss:
                    continue
                H = (sy / ss) * np.eye(BLOCK)
            Hs = H @ s
            sHs = float(s @ Hs)
            if sHs <= 0.0:  # s in H's null space (a clipped exact block): take the pair's curvature along s
                if sy <= 1e-12 * ss:
                    continue
                H = H + (sy / ss) * np.eye(BLOCK)
                Hs = H @ s
                sHs = float(s @ Hs)
            if sy < _DAMPING * sHs:  # Powell's damping: mix in Hs so that s'r = 0.2 s'Hs
                theta = (1.0 - _DAMPING) * sHs / (sHs - sy)
                y = theta * y + (1.0 - theta) * Hs
                sy = float(s @ y)
            H = H - np.outer(Hs, Hs) / sHs + np.outer(y, y) / sy
            self.H[k] = 0.5 * (H + H.T)
            self.updates += 1
