#include "riskplan/dynamics/rover_model.hpp"

#include "riskplan/dynamics/sincos_kernel.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace riskplan::dynamics {

RoverModel::RoverModel(RoverParams params, ResidualNetwork residual)
    : params_(params), residual_(std::move(residual)) {
  params_.validate();
}

State RoverModel::derivative(const State& x, const Control& u, const Disturbance& w) const {
  double ph[4];
  residual_.phiInto(x[3], x[4], ph);
  double sin_th, cos_th;
  sinCosKernel(x[2], &sin_th, &cos_th);
  State dx;
  dx << x[3] * cos_th, x[3] * sin_th, x[4],
      (u[0] - x[3]) * (1.0 / params_.tau_v) + (ph[0] * u[0] + ph[1] * u[1]) + w[0],
      (u[1] - x[4]) * (1.0 / params_.tau_omega) + (ph[2] * u[0] + ph[3] * u[1]) + w[1];
  return dx;
}

State RoverModel::step(const State& x, const Control& u, const Disturbance& w) const {
  const double h = params_.dt;
  const State k1 = derivative(x, u, w);
  const State k2 = derivative(x + 0.5 * h * k1, u, w);
  const State k3 = derivative(x + 0.5 * h * k2, u, w);
  const State k4 = derivative(x + h * k3, u, w);
  return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

Control RoverModel::clip(const Control& u) const {
  return Control(std::clamp(u[0], params_.v_cmd_min, params_.v_cmd_max),
                 std::clamp(u[1], params_.omega_cmd_min, params_.omega_cmd_max));
}

void requireFinite(const char* what, const Eigen::Ref<const Eigen::MatrixXd>& values) {
  if (values.allFinite()) return;
  for (Eigen::Index i = 0; i < values.size(); ++i) {
    const double v = values.data()[i];  // Ref keeps an inner stride of 1 for a MatrixXd view
    if (!std::isfinite(v)) throw std::invalid_argument(std::string(what) + ": expected finite values, got " +
                                                       (std::isnan(v) ? "nan" : v > 0 ? "inf" : "-inf"));
  }
  throw std::invalid_argument(std::string(what) + ": expected finite values");
}

Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor> RoverModel::rollout(const State& x0, const Control& u,
                                                                               int n_steps,
                                                                               const Disturbance& w) const {
  if (n_steps < 0) throw std::invalid_argument("rollout: n_steps must be >= 0, got " + std::to_string(n_steps));
  requireFinite("rollout: x0", x0);
  requireFinite("rollout: u", u);
  requireFinite("rollout: w", w);
  Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor> out(n_steps + 1, 5);
  State x = x0;
  out.row(0) = x.transpose();
  for (int i = 0; i < n_steps; ++i) {
    x = step(x, u, w);
    out.row(i + 1) = x.transpose();
  }
  if (!out.allFinite()) throw std::invalid_argument("rollout: the rollout diverged (non-finite states)");
  return out;
}

}  // namespace riskplan::dynamics
