// The metrics of one stage of a plan (AO-RRT, SCP, Ipopt), built in one place
// for both languages: riskplan_plan writes them (io::trajectoryMetrics), and
// Python's riskplan.planning.metrics.stage_metrics calls this function for
// every stage through the bindings.
//
// Every stage of one plan is reported on the scale of `scoring`, the AO-RRT
// options of the plan's first stage: the closed-loop CVaR of the tracked
// ensemble (cvar_sum, m s) at its alpha and gains, and the collision
// probability at its gains. A search that tracked every edge at that scale
// passes its edge CVaRs; any other trajectory is scored by scorePath.
#pragma once

#include <Eigen/Core>

#include "riskplan/planning/aorrt_options.hpp"
#include "riskplan/planning/collision_probability.hpp"
#include "riskplan/planning/problem.hpp"
#include "riskplan/planning/trajectory_metrics.hpp"

namespace riskplan::planning {

struct StageMetrics {
  TrajectoryMetrics trajectory;              ///< R_traj, control cost, min clearance, duration, knots
  double cvar_sum = 0.0;                     ///< sum of the edges' closed-loop CVaR at cvar_alpha (m s)
  double cvar_alpha = 0.0;                   ///< scoring.alpha
  bool has_collision_probability = false;    ///< a tracking spread was given
  double collision_probability = 0.0;        ///< collisionProbability(...).probability at scoring's gains
  double collision_probability_worst = 0.0;  ///< and its worst node
};

/// states (K+1, 5), controls (K, 2), substeps (K,), durations (K,) s, dense (N, 6) one model step apart.
/// `edge_cvar` (K,): the edges' CVaR when already computed at scoring's alpha and gains (nullptr: scorePath);
/// `spread`: the tracking spread of the collision probability (nullptr: none). Throws std::invalid_argument
/// on inconsistent sizes.
StageMetrics stageMetrics(const PlanningProblem& problem, const Eigen::Ref<const Eigen::MatrixXd>& states,
                          const Eigen::Ref<const Eigen::MatrixXd>& controls, const Eigen::Ref<const Eigen::VectorXi>& substeps,
                          const Eigen::Ref<const Eigen::VectorXd>& durations,
                          const Eigen::Ref<const DenseTrajectory>& dense, const AoRrtOptions& scoring,
                          const Eigen::VectorXd* edge_cvar = nullptr, const TrackingSpread* spread = nullptr);

}  // namespace riskplan::planning
