// The metrics every stage reports (AO-RRT, SCP, Ipopt; the CLI, the Python API
// and riskplan_plan): one definition, which Python calls through the bindings
// (riskplan.planning.metrics).
#pragma once

#include <Eigen/Core>

#include "riskplan/planning/control_options.hpp"
#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::planning {

struct TrajectoryMetrics {
  double joint_collision_risk = 0.0;  ///< the paper's R_traj over knots 1..K
  double control_cost = 0.0;          ///< sum_k (R_v v_k^2 + R_omega omega_k^2) dt_k of the commands
  double min_clearance = 0.0;         ///< m: smallest rover-disc clearance over the dense substeps; +inf with no
                                      ///< obstacles (JSON writes it as null); < 0 overlaps a nominal obstacle
  double duration_s = 0.0;            ///< sum of the edge durations
  Eigen::Index knots = 0;             ///< K + 1
};

/// states (K+1, >= 2) knots [x, y, ...]; controls (K, 2); durations (K,) s; dense (N, >= 3) rows [t, x, y, ...].
/// Throws std::invalid_argument on inconsistent sizes.
TrajectoryMetrics trajectoryMetrics(const risk::ObstacleField& field, const Eigen::Ref<const Eigen::MatrixXd>& states,
                                    const Eigen::Ref<const Eigen::MatrixXd>& controls,
                                    const Eigen::Ref<const Eigen::VectorXd>& durations,
                                    const Eigen::Ref<const Eigen::MatrixXd>& dense, const ControlOptions& control);

}  // namespace riskplan::planning
