// Conversions between riskplan's states and the OMPL state space of
// ompl_problem.hpp (SE(2) x R^2 x R: pose, velocities, accumulated cost), and
// riskplan's goal region as an OMPL goal. Shared by the problem and the
// AO-RRT planner of the bridge.
#pragma once

#include <ompl/base/State.h>
#include <ompl/base/goals/GoalRegion.h>

#include "riskplan/planning/problem.hpp"

namespace riskplan::ompl_bridge {

planning::State toState(const ompl::base::State* s);
/// The accumulated-cost coordinate.
double& costOf(ompl::base::State* s);
double costOf(const ompl::base::State* s);
void fromState(const planning::State& x, double cost, ompl::base::State* s);

/// The scenario's goal region (position tolerance, heading tolerance when set).
class GoalRegion : public ompl::base::GoalRegion {
 public:
  GoalRegion(const ompl::base::SpaceInformationPtr& si, const planning::PlanningProblem& p);
  double distanceGoal(const ompl::base::State* s) const override;

 private:
  const planning::PlanningProblem& p_;
};

}  // namespace riskplan::ompl_bridge
