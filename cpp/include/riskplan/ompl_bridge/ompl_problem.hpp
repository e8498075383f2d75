// The planning problem on OMPL's control::SpaceInformation, so that OMPL's
// own control::SST and control::RRT plan the very same problem as AO-RRT:
//
//   state space: SE(2) x R^2 (v_x, omega) x R (accumulated cost, weight 0 in
//                the distance); control space R^2 within the command bounds;
//   propagator:  one RK4 substep of the nominal + residual model per OMPL
//                step (propagation step size = dt, control durations in
//                [min_substeps, max_substeps]), adding to the cost coordinate
//                effort + time + risk_weight * max(0, -RiskSDF(p)) dt, a
//                nominal-state surrogate of the CVaR edge cost (OMPL 1.5 costs
//                motions by their end states only);
//   validity:    the FCL footprint check and workspace bounds;
//   goal:        the scenario's goal region.
//
// AO-RRT runs on it as an ompl::base::Planner (AoRrtOmplPlanner); it solves
// with riskplan's planner and hands the path back as a PathControl. Every
// plan is then scored by planning::scorePath, the one cost for all.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/control/SpaceInformation.h>
#include <string>

#include "riskplan/planning/aorrt.hpp"

namespace riskplan::ompl_bridge {

struct OmplRun {
  std::string planner;     ///< "aorrt", "sst" or "rrt"
  bool solved = false;     ///< an exact solution was found
  double time_s = 0.0;     ///< wall time of solve()
  std::size_t iterations = 0;  ///< planner iterations run (termination checks for SST/RRT)
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> controls;  ///< (K, 2)
  Eigen::VectorXi substeps;                                             ///< (K,)
};

/// The problem on OMPL's types: space information (state space, control
/// space, propagator, validity checker) and a problem definition with the
/// start, riskplan's goal region and the accumulated-cost objective.
struct OmplProblem {
  ompl::control::SpaceInformationPtr si;
  ompl::base::ProblemDefinitionPtr pdef;
};
OmplProblem makeOmplProblem(const planning::PlanningProblem& problem, const planning::AoRrtOptions& options);

/// Plan `problem` with one of "aorrt", "sst", "rrt" through OMPL for at
/// most `time_limit` seconds and, when `max_iterations` > 0, at most that
/// many planner iterations (an iteration budget makes a run independent of
/// the machine's load: for SST and RRT one iteration is one evaluation of the
/// termination condition, i.e. one pass of their sampling loop; for AO-RRT it
/// is AoRrtOptions::max_iterations). OMPL's random seed is process-global: it
/// is set (ompl::RNG::setSeed) on the first call only, from `seed`.
OmplRun runOmplPlanner(const planning::PlanningProblem& problem, const planning::AoRrtOptions& options,
                       const std::string& planner, double time_limit, std::uint64_t seed,
                       std::size_t max_iterations = 0);

/// OMPL's version, e.g. "1.5.2".
std::string omplVersion();

}  // namespace riskplan::ompl_bridge
