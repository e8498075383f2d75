#include "riskplan/planning/collision_probability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::planning {
namespace {

double normalCdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

void checkDense(const Eigen::Ref<const DenseTrajectory>& dense, double dt, const char* who) {
  if (dense.rows() < 2)
    throw std::invalid_argument(std::string(who) + ": expected a dense reference of at least 2 rows, got " +
                                std::to_string(dense.rows()));
  if (!dense.allFinite()) throw std::invalid_argument(std::string(who) + ": the dense reference has non-finite values");
  for (Eigen::Index i = 1; i < dense.rows(); ++i)
    if (std::abs(dense(i, 0) - dense(i - 1, 0) - dt) > 1e-6 * std::max(1.0, dt))
      throw std::invalid_argument(std::string(who) + ": dense rows must be one model step (dt = " +
                                  std::to_string(dt) + " s) apart; rows " + std::to_string(i - 1) + " and " +
                                  std::to_string(i) + " are " + std::to_string(dense(i, 0) - dense(i - 1, 0)) +
                                  " s apart");
}

/// Node coordinates of one axis: n points evenly over [lo, hi] (the midpoint when n == 1).
Eigen::VectorXd axisNodes(const Eigen::Vector2d& range, int n) {
  if (n == 1) return Eigen::VectorXd::Constant(1, 0.5 * (range[0] + range[1]));
  return Eigen::VectorXd::LinSpaced(n, range[0], range[1]);
}

/// Unnormalised Gaussian weights at `x` for centre c and the interval half-width q at two-sided quantile z.
Eigen::VectorXd axisWeights(const Eigen::VectorXd& x, double c, double q, double z) {
  if (!(q > 0.0)) return Eigen::VectorXd::Ones(x.size());
  const double s = q / z;
  return (-0.5 * ((x.array() - c) / s).square()).exp().matrix();
}

}  // namespace

void TrackingSpread::validate() const {
  auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("tracking spread: " + field + " " + why);
  };
  if (!(confidence > 0.0 && confidence < 1.0)) bad("confidence", "must be in (0, 1), got " + std::to_string(confidence));
  if (!center.allFinite()) bad("center", "must be finite");
  if (!(linear.allFinite() && linear[0] <= linear[1])) bad("linear", "must be a finite [lo, hi] with lo <= hi");
  if (!(angular.allFinite() && angular[0] <= angular[1])) bad("angular", "must be a finite [lo, hi] with lo <= hi");
  if (n_linear < 1 || n_angular < 1) bad("resolution", "must be >= 1 per axis");
  if (!(std::isfinite(window_s) && window_s >= 0.0)) bad("window_s", "must be >= 0");
}

Eigen::MatrixX2d slipAdjustedFeedforward(const dynamics::RoverModel& model,
                                         const Eigen::Ref<const DenseTrajectory>& dense) {
  const auto& p = model.params();
  Eigen::MatrixX2d ff(dense.rows(), 2);
  for (Eigen::Index i = 0; i < dense.rows(); ++i) {
    const Eigen::Vector2d v(dense(i, 4), dense(i, 5));
    const Eigen::Matrix2d ph = model.residual().phi(v);
    const double g_v = std::clamp(1.0 + p.tau_v * ph(0, 0), 0.3, 3.0);
    const double g_w = std::clamp(1.0 + p.tau_omega * ph(1, 1), 0.3, 3.0);
    ff(i, 0) = v[0] / g_v;
    ff(i, 1) = v[1] / g_w;
  }
  return ff;
}

Eigen::Matrix<double, Eigen::Dynamic, 5> trackReference(const dynamics::RoverModel& model, const ControlOptions& gains,
                                                        const Eigen::Ref<const DenseTrajectory>& dense,
                                                        const Eigen::MatrixX2d& feedforward,
                                                        const dynamics::Disturbance& w) {
  if (feedforward.rows() < dense.rows() - 1)
    throw std::invalid_argument("trackReference: expected one feed-forward command per reference row");
  Eigen::Matrix<double, Eigen::Dynamic, 5> out(dense.rows(), 5);
  dynamics::State x = dense.row(0).segment<5>(1).transpose();
  out.row(0) = x.transpose();
  for (Eigen::Index i = 0; i + 1 < dense.rows(); ++i) {
    const Eigen::Vector2d c = kanayamaCommand(gains, x[0], x[1], x[2], dense(i, 1), dense(i, 2), dense(i, 3),
                                              feedforward(i, 0), feedforward(i, 1));
    x = model.step(x, model.clip(c), w);
    out.row(i + 1) = x.transpose();
  }
  return out;
}

CollisionProbability collisionProbability(const PlanningProblem& problem, const ControlOptions& gains,
                                          const Eigen::Ref<const DenseTrajectory>& dense, const TrackingSpread& spread) {
  spread.validate();
  const auto& model = problem.model;
  checkDense(dense, model.params().dt, "collision probability");
  const risk::ObstacleField& field = *problem.field;
  const double z = risk::inverseNormalCdf(0.5 * (1.0 + spread.confidence));
  const Eigen::VectorXd l = axisNodes(spread.linear, spread.n_linear), e = axisNodes(spread.angular, spread.n_angular);
  const Eigen::VectorXd wl = axisWeights(l, spread.center[0], 0.5 * (spread.linear[1] - spread.linear[0]), z);
  const Eigen::VectorXd we = axisWeights(e, spread.center[1], 0.5 * (spread.angular[1] - spread.angular[0]), z);
  const Eigen::Index M = l.size() * e.size(), n_obs = static_cast<Eigen::Index>(field.size());

  CollisionProbability out;
  out.nodes.resize(2, M);
  out.weights.resize(M);
  out.node_probability.resize(M);
  out.clearance.setConstant(M, n_obs, std::numeric_limits<double>::infinity());
  const Eigen::MatrixX2d ff = slipAdjustedFeedforward(model, dense);
  for (Eigen::Index a = 0; a < l.size(); ++a)
    for (Eigen::Index b = 0; b < e.size(); ++b) {
      const Eigen::Index m = a * e.size() + b;  // linear varies slowest, as in the grid M
      out.nodes.col(m) << l[a], e[b];
      out.weights[m] = wl[a] * we[b];
      const auto tracked = trackReference(model, gains, dense, ff, out.nodes.col(m));
      double survive = 1.0;
      for (Eigen::Index i = 0; i < n_obs; ++i) {
        double c = std::numeric_limits<double>::infinity();
        for (Eigen::Index t = 0; t < tracked.rows(); ++t)
          c = std::min(c, field.clearance(static_cast<std::size_t>(i), tracked.row(t).head<2>().transpose()));
        out.clearance(m, i) = c;
        survive *= normalCdf(c / field.obstacles()[static_cast<std::size_t>(i)].sigma);
      }
      out.node_probability[m] = 1.0 - survive;
    }
  out.weights /= out.weights.sum();
  out.probability = std::clamp(out.weights.dot(out.node_probability), 0.0, 1.0);
  out.worst = out.node_probability.maxCoeff();
  return out;
}

}  // namespace riskplan::planning
