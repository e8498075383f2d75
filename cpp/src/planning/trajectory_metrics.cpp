#include "riskplan/planning/trajectory_metrics.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace riskplan::planning {

TrajectoryMetrics trajectoryMetrics(const risk::ObstacleField& field, const Eigen::Ref<const Eigen::MatrixXd>& states,
                                    const Eigen::Ref<const Eigen::MatrixXd>& controls,
                                    const Eigen::Ref<const Eigen::VectorXd>& durations,
                                    const Eigen::Ref<const Eigen::MatrixXd>& dense, const ControlOptions& control) {
  auto shape = [](const Eigen::Ref<const Eigen::MatrixXd>& m) {
    return "(" + std::to_string(m.rows()) + ", " + std::to_string(m.cols()) + ")";
  };
  if (states.rows() < 1 || states.cols() < 2)
    throw std::invalid_argument("trajectoryMetrics: states must be (K+1, >= 2), got " + shape(states));
  const Eigen::Index K = states.rows() - 1;
  if (controls.rows() != K || controls.cols() != 2)
    throw std::invalid_argument("trajectoryMetrics: controls must be (" + std::to_string(K) + ", 2) for " +
                                std::to_string(K + 1) + " knots, got " + shape(controls));
  if (durations.size() != K)
    throw std::invalid_argument("trajectoryMetrics: durations must have " + std::to_string(K) + " values, got " +
                                std::to_string(durations.size()));
  if (dense.cols() < 3) throw std::invalid_argument("trajectoryMetrics: dense must be (N, >= 3), got " + shape(dense));
  TrajectoryMetrics m;
  const Eigen::MatrixX2d knots = states.leftCols<2>();
  m.joint_collision_risk = field.trajectoryRisk(knots);
  for (Eigen::Index k = 0; k < K; ++k)
    m.control_cost += controlEffort(control, controls.row(k).transpose(), durations[k]);
  m.min_clearance = std::numeric_limits<double>::infinity();
  if (!field.obstacles().empty())
    for (Eigen::Index i = 0; i < dense.rows(); ++i)
      m.min_clearance = std::min(m.min_clearance, field.minClearance(dense.row(i).segment<2>(1).transpose()));
  m.duration_s = durations.sum();
  m.knots = K + 1;
  return m;
}

}  // namespace riskplan::planning
