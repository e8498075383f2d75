// Scoring a control path with AO-RRT's own edge cost, whoever planned it:
// the nominal reference of each (control, substeps) edge is re-simulated
// from the start, checked for validity, tracked under all of M, and costed
// as effort + time + risk_weight * CVaR (edge_evaluator.hpp). This is how the
// OMPL peers' plans are compared with AO-RRT's on equal terms.
#pragma once

#include <Eigen/Core>

#include "riskplan/planning/aorrt.hpp"

namespace riskplan::planning {

struct PathScore {
  bool valid = false;        ///< every substep inside the workspace and collision-free
  bool reaches_goal = false;
  double cost = 0.0;         ///< sum of edge costs
  double cvar_sum = 0.0;     ///< sum of edge CVaRs (m s)
  double effort = 0.0;       ///< sum of (R_v v^2 + R_w w^2) T
  double unknown_m = 0.0;    ///< m of the references in unknown space (PlanningProblem::unknown)
  Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor> states;  ///< re-simulated knots (K + 1, 5)
};

PathScore scorePath(const PlanningProblem& problem, const AoRrtOptions& options,
                    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& controls,
                    const Eigen::Ref<const Eigen::VectorXi>& substeps);

}  // namespace riskplan::planning
