#include "riskplan/planning/stage_metrics.hpp"

#include <stdexcept>
#include <string>

#include "riskplan/planning/path_score.hpp"

namespace riskplan::planning {

StageMetrics stageMetrics(const PlanningProblem& problem, const Eigen::Ref<const Eigen::MatrixXd>& states,
                          const Eigen::Ref<const Eigen::MatrixXd>& controls, const Eigen::Ref<const Eigen::VectorXi>& substeps,
                          const Eigen::Ref<const Eigen::VectorXd>& durations,
                          const Eigen::Ref<const DenseTrajectory>& dense, const AoRrtOptions& scoring,
                          const Eigen::VectorXd* edge_cvar, const TrackingSpread* spread) {
  StageMetrics m;
  m.trajectory = trajectoryMetrics(*problem.field, states, controls, durations, dense, scoring.control);
  const Eigen::Index K = controls.rows();
  if (substeps.size() != K)
    throw std::invalid_argument("stageMetrics: substeps must have " + std::to_string(K) + " values, got " +
                                std::to_string(substeps.size()));
  if (edge_cvar != nullptr) {
    if (edge_cvar->size() != K)
      throw std::invalid_argument("stageMetrics: edge_cvar must have " + std::to_string(K) + " values, got " +
                                  std::to_string(edge_cvar->size()));
    m.cvar_sum = edge_cvar->sum();
  } else {
    const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> u = controls;
    m.cvar_sum = scorePath(problem, scoring, u, substeps).cvar_sum;
  }
  m.cvar_alpha = scoring.alpha;
  if (spread != nullptr && dense.rows() >= 1) {
    // a plan that does not move (its start already in the goal region) stands at its one state for a step
    DenseTrajectory standing(2, 6);
    if (dense.rows() == 1) {
      standing.row(0) = dense.row(0);
      standing.row(1) = dense.row(0);
      standing(1, 0) += problem.model.params().dt;
      standing.block<1, 2>(0, 4).setZero();
      standing.block<1, 2>(1, 4).setZero();
    }
    const CollisionProbability p = dense.rows() >= 2
                                       ? collisionProbability(problem, scoring.control, dense, *spread)
                                       : collisionProbability(problem, scoring.control, standing, *spread);
    m.has_collision_probability = true;
    m.collision_probability = p.probability;
    m.collision_probability_worst = p.worst;
  }
  return m;
}

}  // namespace riskplan::planning
