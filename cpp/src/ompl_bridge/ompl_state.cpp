#include "riskplan/ompl_bridge/ompl_state.hpp"

#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/SE2StateSpace.h>

#include <algorithm>
#include <cmath>

#include "riskplan/geometry/angles.hpp"

namespace riskplan::ompl_bridge {
namespace ob = ompl::base;
using planning::State;

State toState(const ob::State* s) {
  const auto* c = s->as<ob::CompoundState>();
  const auto* se2 = c->as<ob::SE2StateSpace::StateType>(0);
  const auto* vel = c->as<ob::RealVectorStateSpace::StateType>(1);
  State x;
  x << se2->getX(), se2->getY(), se2->getYaw(), vel->values[0], vel->values[1];
  return x;
}

double& costOf(ob::State* s) { return s->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(2)->values[0]; }
double costOf(const ob::State* s) {
  return s->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(2)->values[0];
}

void fromState(const State& x, double cost, ob::State* s) {
  auto* c = s->as<ob::CompoundState>();
  auto* se2 = c->as<ob::SE2StateSpace::StateType>(0);
  se2->setXY(x[0], x[1]);
  se2->setYaw(geometry::wrapAngle(x[2]));
  auto* vel = c->as<ob::RealVectorStateSpace::StateType>(1);
  vel->values[0] = x[3];
  vel->values[1] = x[4];
  costOf(s) = cost;
}

GoalRegion::GoalRegion(const ob::SpaceInformationPtr& si, const planning::PlanningProblem& p)
    : ob::GoalRegion(si), p_(p) {
  setThreshold(1e-9);
}

double GoalRegion::distanceGoal(const ob::State* s) const {
  const State x = toState(s);
  double d = std::max(0.0, p_.goalDistance(x) - p_.goal_tolerance_position);
  if (p_.goal_tolerance_heading > 0.0)
    d += std::max(0.0, std::abs(geometry::wrapAngle(x[2] - p_.goal[2])) - p_.goal_tolerance_heading);
  return d;
}

}  // namespace riskplan::ompl_bridge
