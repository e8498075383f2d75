// The unicycle tracking controller of Kanayama et al. (1990), as used by the
// paper to track each edge's open-loop reference in closed loop.
//
// Error in the robot frame: [e_x, e_y, e_th] = R(theta)^T [x_r - x, y_r - y, theta_r - theta]
// (e_th wrapped to (-pi, pi]). Commands:
//   v_cmd     = v_r cos(e_th) + k_x e_x
//   omega_cmd = omega_r + v_r k_y e_y + |v_r| k_theta sin(e_th)
// with (v_r, omega_r) the reference's feed-forward command. The heading term
// takes |v_r|: Kanayama's law is stated for v_r > 0, and with v_r it would
// turn the heading error the wrong way when reversing (the tracking error
// then grows, e-folding in a few seconds: 0.7 m over a 15 s reverse on the
// ground-truth plant). With |v_r| the linearised error dynamics
// (e_y' = v_r e_th, e_th' = -(v_r k_y e_y + |v_r| k_theta e_th)) have the
// characteristic polynomial s^2 + |v_r| k_theta s + v_r^2 k_y in both
// directions: stable, and critically damped at k_theta = 2 sqrt(k_y). With zero error
// the controller returns the reference command exactly, so the tracked
// rollout under zero disturbance is the reference itself.
//
// Twins: riskplan.planning.tracking.kanayama_command (Python, numpy and JAX);
// tests/python/test_aorrt.py (the tracked ensemble, C++ against JAX) and
// tests/python/test_one_definition.py (the command itself) hold them equal.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "riskplan/dynamics/sincos_kernel.hpp"
#include "riskplan/geometry/angles.hpp"
#include "riskplan/planning/control_options.hpp"

namespace riskplan::planning {

using geometry::wrapAngle;

/// Tracking command for actual pose (x, y, theta) against reference pose
/// (xr, yr, thr) with feed-forward command (v_r, omega_r).
inline Eigen::Vector2d kanayamaCommand(const ControlOptions& g, double x, double y, double theta, double xr,
                                       double yr, double thr, double v_r, double omega_r) {
  double s, c;
  dynamics::sinCosKernel(theta, &s, &c);
  const double dx = xr - x, dy = yr - y;
  const double ex = c * dx + s * dy;
  const double ey = -s * dx + c * dy;
  const double eth = wrapAngle(thr - theta);
  double sin_eth, cos_eth;
  dynamics::sinCosKernel(eth, &sin_eth, &cos_eth);
  return {v_r * cos_eth + g.k_x * ex, omega_r + v_r * g.k_y * ey + std::abs(v_r) * g.k_theta * sin_eth};
}

}  // namespace riskplan::planning
