// Risk-aware AO-RRT as an OMPL planner (ompl::base::Planner), so that OMPL
// tools (Benchmark, SimpleSetup, Planner Arena) drive it like SST or RRT:
//
//  - start and goal come from the ProblemDefinition: the first start state,
//    and a goal that is either riskplan's own goal region (ompl_problem.hpp)
//    or an ompl::base::GoalState, whose threshold is taken as the position
//    tolerance (metres); any other goal type is UNRECOGNIZED_GOAL_TYPE;
//  - its parameters are declared with ranges (params(): risk_weight, alpha,
//    goal_bias, extension_candidates, min_substeps, max_substeps,
//    cost_weight, time_weight);
//  - solve() is anytime and resumable: a second call goes on growing the
//    same tree from where the first stopped (until clear(), or a new
//    problem definition); every improved path is added to the
//    ProblemDefinition; the progress property "best cost REAL" reports the
//    bound;
//  - the termination condition decides when solve() returns (polled about
//    every 10 ms); AoRrtOptions::max_iterations, when > 0, also ends each
//    call after that many more iterations.
#pragma once

#include <ompl/base/Planner.h>
#include <ompl/control/SpaceInformation.h>

#include <memory>

#include "riskplan/planning/aorrt.hpp"

namespace riskplan::ompl_bridge {

class AoRrtOmplPlanner : public ompl::base::Planner {
 public:
  AoRrtOmplPlanner(const ompl::control::SpaceInformationPtr& si, const planning::PlanningProblem& problem,
                   const planning::AoRrtOptions& options);
  ~AoRrtOmplPlanner() override;

  ompl::base::PlannerStatus solve(const ompl::base::PlannerTerminationCondition& ptc) override;
  void clear() override;
  void setProblemDefinition(const ompl::base::ProblemDefinitionPtr& pdef) override;

  const planning::AoRrtOptions& options() const { return options_; }
  /// Iterations of the search so far (all solve() calls since the last clear()).
  std::int64_t iterations() const { return iterations_; }
  /// Best cost found so far (infinity when none).
  double bestCost() const { return best_cost_; }

 private:
  template <class T>
  void declareOption(const std::string& name, T planning::AoRrtOptions::*field, const std::string& range);
  void setOptions(const planning::AoRrtOptions& options);
  ompl::base::PlannerStatus startSearch();

  ompl::control::SpaceInformationPtr csi_;
  const planning::PlanningProblem& base_;
  planning::AoRrtOptions options_;
  std::unique_ptr<planning::PlanningProblem> problem_;  // base_ with the ProblemDefinition's start and goal
  std::unique_ptr<planning::AoRrtPlanner> planner_;
  std::int64_t iterations_ = 0;
  double best_cost_;
};

}  // namespace riskplan::ompl_bridge
