"""The Kanayama tracking controller, the Python side's one definition, for
numpy (batched over runs: Monte Carlo) and JAX (differentiated: SCP).

Error in the robot frame: [e_x, e_y, e_th] = R(theta)^T [x_r - x, y_r - y, theta_r - theta]
(e_th wrapped to (-pi, pi]). Commands, for feed-forward (v_r, omega_r):

    v_cmd     = v_r cos(e_th) + k_x e_x
    omega_cmd = omega_r + v_r k_y e_y + |v_r| k_theta sin(e_th)

(the heading term takes |v_r| so that reversing is stable too; the C++
header explains why).

Its C++ twin is ``riskplan::planning::kanayamaCommand``
(cpp/include/riskplan/planning/tracking_controller.hpp);
tests/python/test_one_definition.py holds the two equal, and
tests/python/test_aorrt.py the tracked ensembles built on them.
"""

from __future__ import annotations

import numpy as np

from riskplan.angles import wrap_angle


def kanayama_command(g, pose, ref, u_ff, xp=np):
    """Tracking command (..., 2), gains k_x, k_y, k_theta of ``g`` (a ``_core.ControlOptions``), for poses (..., >= 3) [x, y, theta] against reference poses (..., >= 3)
    with feed-forward (..., 2) [v_r, omega_r]; ``xp`` is numpy or jax.numpy. Not clipped."""
    c, s = xp.cos(pose[..., 2]), xp.sin(pose[..., 2])
    dx, dy = ref[..., 0] - pose[..., 0], ref[..., 1] - pose[..., 1]
    ex = c * dx + s * dy
    ey = -s * dx + c * dy
    eth = wrap_angle(ref[..., 2] - pose[..., 2], xp)
    v_r, w_r = u_ff[..., 0], u_ff[..., 1]
    return xp.stack([v_r * xp.cos(eth) + g.k_x * ex, w_r + v_r * g.k_y * ey + xp.abs(v_r) * g.k_theta * xp.sin(eth)],
                    axis=-1)


def tracked_command(g, pose, ref, u_ff, u_lo, u_hi, xp=np):
    """The command a tracked rover applies (..., 2): Kanayama's (:func:`kanayama_command`), clipped to the
    command bounds ``u_lo``, ``u_hi`` (2,) [v_cmd, omega_cmd] (m/s, rad/s). The one tracked step of the Python
    side: the Monte Carlo (riskplan.evaluation.montecarlo) and the drive's rover (riskplan.driving.rover) apply
    it at every controller step."""
    return xp.clip(kanayama_command(g, pose, ref, u_ff, xp), u_lo, u_hi)


def slip_adjusted_feedforward(model, dense) -> np.ndarray:
    """(T, 2) feed-forward commands for a dense reference (T, 6) [t, x, y, theta, v_x, omega].

    The reference *velocity* (v_x, omega) of each substep, divided by the learned steady-state gain
    g(v_r) = 1 + tau Phi(v_r)_ii of the nominal + residual model (clipped to [0.3, 3]): at rest
    v = u + tau Phi(v) u, so u_ff = v_r / g(v_r) is the command that holds the velocity v_r the plan moves at,
    slip included. This is what the paper's rover does (slip-adjusted feed-forward velocities); the planner's
    own held command is not used, since the plan's reference velocity already carries its response to it.
    One definition, in C++ (``riskplan::planning::slipAdjustedFeedforward``), which the collision probability
    (riskplan.planning.collision_probability) uses too.
    """
    from riskplan import _core

    return np.asarray(_core.slip_adjusted_feedforward(model.rover_model(), np.ascontiguousarray(dense, dtype=float)))
