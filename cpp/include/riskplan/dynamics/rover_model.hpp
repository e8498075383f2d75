// The uncertain rover model of the paper's eq. (1):
//   x = [x, y, theta, v_x, omega]   (m, m, rad, m/s, rad/s)
//   u = [v_cmd, omega_cmd]          (m/s, rad/s)
//   x_dot     = v_x cos(theta),  y_dot = v_x sin(theta),  theta_dot = omega
//   v_x_dot   = (v_cmd - v_x) / tau_v         + d_1(v, u) + w_1
//   omega_dot = (omega_cmd - omega) / tau_omega + d_2(v, u) + w_2
// with the learned residual d(v, u) = Phi(v) u and a disturbance w = (l, e)
// drawn from the conformal set M (m/s^2, rad/s^2). Integrated by classical
// RK4 with step params.dt, control and disturbance held over the step.
// The JAX twin is python/riskplan/dynamics/model_jax.py (parity-tested).
#pragma once

#include <Eigen/Core>
#include <memory>

#include "riskplan/dynamics/residual_network.hpp"
#include "riskplan/dynamics/rover_params.hpp"

namespace riskplan::dynamics {

using State = Eigen::Matrix<double, 5, 1>;
using Control = Eigen::Vector2d;
using Disturbance = Eigen::Vector2d;

/// Throws std::invalid_argument "<what>: expected finite values, got <v>" unless every value is finite: the check
/// at each boundary where states, controls or disturbances enter a rollout (the rollouts themselves do not check,
/// so that a NaN never leaves one silently; step() is the hot path and trusts its caller).
void requireFinite(const char* what, const Eigen::Ref<const Eigen::MatrixXd>& values);

class RoverModel {
 public:
  RoverModel(RoverParams params, ResidualNetwork residual);
  explicit RoverModel(const ModelFile& file) : RoverModel(file.rover, file.residual) {}

  const RoverParams& params() const { return params_; }
  const ResidualNetwork& residual() const { return residual_; }

  /// The continuous-time derivative x_dot(x, u, w).
  State derivative(const State& x, const Control& u, const Disturbance& w) const;
  /// One RK4 step of length params().dt.
  State step(const State& x, const Control& u, const Disturbance& w) const;
  /// Controls clipped to the command bounds.
  Control clip(const Control& u) const;
  /// Open-loop rollout: n_steps RK4 steps of one held control; (n_steps + 1) x 5, row 0 = x0. Non-finite x0, u or
  /// w throw std::invalid_argument.
  Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor> rollout(const State& x0, const Control& u, int n_steps,
                                                                     const Disturbance& w) const;

 private:
  RoverParams params_;
  ResidualNetwork residual_;
};

}  // namespace riskplan::dynamics
