// Hard validity of rover poses: the rover disc against the obstacle set and
// the workspace bounds, checked with FCL (dynamic AABB tree broad phase and
// boolean narrow-phase collide).
//
// The 2-D problem is lifted to 3-D: each obstacle becomes a vertical prism
// (a cylinder for a circle, a convex prism for a polygon) spanning
// z in [-h, h] with h > r, and the rover disc of radius r becomes a sphere of
// radius r centred at z = 0. Because the prisms are vertical and taller than
// the sphere, the sphere meets a prism exactly when the disc meets its
// footprint.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::collision {

using geometry::Vec2;

class FootprintChecker {
 public:
  /// `workspace` = (width, height) in metres; the rover centre must stay in
  /// [r, width - r] x [r, height - r].
  FootprintChecker(const risk::ObstacleField& field, const Eigen::Vector2d& workspace);
  ~FootprintChecker();
  FootprintChecker(const FootprintChecker&) = delete;
  FootprintChecker& operator=(const FootprintChecker&) = delete;

  /// True when the disc centred at p lies inside the workspace bounds.
  bool insideWorkspace(const Vec2& p) const;
  /// True when the disc centred at p touches or overlaps any obstacle (FCL).
  bool inCollision(const Vec2& p) const;
  /// Inside the workspace and collision-free.
  bool isValid(const Vec2& p) const { return insideWorkspace(p) && !inCollision(p); }
  /// Unsigned FCL distance (m) between the disc at p and obstacle i
  /// (GST_INDEP solver); zero when they touch. For cross-checks in tests.
  double fclDistance(std::size_t i, const Vec2& p) const;

  double robotRadius() const { return robot_radius_; }
  const Eigen::Vector2d& workspace() const { return workspace_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double robot_radius_;
  Eigen::Vector2d workspace_;
};

}  // namespace riskplan::collision
