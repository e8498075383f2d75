// A planning problem: the rover model, the uncertain obstacle field, the
// footprint checker, start, goal region and the disturbance set M. Shared,
// read-only, by AO-RRT, the OMPL peers and the on-board tool.
#pragma once

#include <Eigen/Core>
#include <memory>

#include "riskplan/collision/footprint_checker.hpp"
#include "riskplan/dynamics/rover_model.hpp"
#include "riskplan/planning/unknown_space.hpp"
#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::planning {

using dynamics::Control;
using dynamics::State;
using Disturbances = Eigen::Matrix<double, 2, Eigen::Dynamic>;  ///< (2, M): (l, e) per column, m/s^2 and rad/s^2

/// The clearance (m) every planner keeps between the rover disc and a nominal obstacle boundary: AO-RRT's and the
/// OMPL peers' hard check (AoRrtOptions::clearance_margin) and the SCP's d_safe default, one definition.
inline constexpr double kDefaultClearanceMargin = 0.05;

struct PlanningProblem {
  /// Validates sizes and domains (std::invalid_argument) and builds the FCL checker.
  PlanningProblem(dynamics::RoverModel model, risk::ObstacleField field, const Eigen::Vector2d& workspace,
                  const State& start, const State& goal, double goal_tolerance_position,
                  double goal_tolerance_heading, const Disturbances& disturbances);

  dynamics::RoverModel model;
  std::shared_ptr<const risk::ObstacleField> field;
  std::shared_ptr<const collision::FootprintChecker> checker;
  Eigen::Vector2d workspace;  ///< width, height (m)
  State start;
  State goal;
  double goal_tolerance_position;  ///< m
  double goal_tolerance_heading;   ///< rad; <= 0 means any heading
  Disturbances disturbances;       ///< the grid M, (2, M)
  /// Unseen space AO-RRT prices per metre (unknown_space.hpp; AoRrtOptions::unknown_cost_per_m), never an
  /// obstacle: empty unless set (then unseen space, if any, is in `field` as obstacles).
  std::shared_ptr<const UnknownSpace> unknown = std::make_shared<const UnknownSpace>();

  /// Is x in the goal region (position, and heading when a tolerance is set)?
  bool inGoal(const State& x) const;
  /// Distance from the position of x to the goal position (m).
  double goalDistance(const State& x) const;
  /// The margin a planner can hold from this start: min(requested, the start's clearance), so that a rover that
  /// starts closer to an obstacle than the margin may still drive away (m; <= 0 means the FCL check alone).
  double holdableMargin(double requested) const;
  /// Hard validity of a rover position with a clearance margin (m): inside the workspace, FCL collision-free, and,
  /// for margin > 0, a rover-disc clearance of at least `margin` to every nominal obstacle.
  bool isValid(const Eigen::Vector2d& p, double margin) const {
    return checker->isValid(p) && (margin <= 0.0 || field->minClearance(p) >= margin);
  }
};

}  // namespace riskplan::planning
