#include "riskplan/planning/problem.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "riskplan/planning/tracking_controller.hpp"

namespace riskplan::planning {

PlanningProblem::PlanningProblem(dynamics::RoverModel model_, risk::ObstacleField field_,
                                 const Eigen::Vector2d& workspace_, const State& start_, const State& goal_,
                                 double tol_pos, double tol_heading, const Disturbances& disturbances_)
    : model(std::move(model_)),
      field(std::make_shared<risk::ObstacleField>(std::move(field_))),
      workspace(workspace_),
      start(start_),
      goal(goal_),
      goal_tolerance_position(tol_pos),
      goal_tolerance_heading(tol_heading),
      disturbances(disturbances_) {
  checker = std::make_shared<collision::FootprintChecker>(*field, workspace);
  if (!start.allFinite() || !goal.allFinite()) throw std::invalid_argument("problem: start and goal must be finite");
  if (!(std::isfinite(tol_pos) && tol_pos > 0.0))
    throw std::invalid_argument("problem: goal position tolerance must be > 0, got " + std::to_string(tol_pos));
  if (disturbances.cols() < 1) throw std::invalid_argument("problem: the disturbance set M is empty");
  if (!disturbances.allFinite()) throw std::invalid_argument("problem: the disturbance set M has non-finite values");
  if (!checker->isValid(start.head<2>())) throw std::invalid_argument("problem: start is in collision or outside the workspace");
}

bool PlanningProblem::inGoal(const State& x) const {
  if (goalDistance(x) > goal_tolerance_position) return false;
  return goal_tolerance_heading <= 0.0 || std::abs(wrapAngle(x[2] - goal[2])) <= goal_tolerance_heading;
}

double PlanningProblem::holdableMargin(double requested) const {
  return std::min(requested, field->minClearance(start.head<2>()));
}

double PlanningProblem::goalDistance(const State& x) const { return (x.head<2>() - goal.head<2>()).norm(); }

}  // namespace riskplan::planning
