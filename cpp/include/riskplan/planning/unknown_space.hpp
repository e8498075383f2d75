// Unknown space as a price, not an obstacle: the space no capture saw, where a route may go but pays for it.
//
// A drive plans through unseen space (the freespace assumption: LaValle, Planning Algorithms 12.3.1; nav2's
// allow_unknown) and commits only what it has seen (FASTER's point R, the Python drive's commitment rule).
// AO-RRT charges an edge `unknown_cost_per_m` (AoRrtOptions) per metre of its nominal reference along which the
// rover disc overlaps an unknown region: the expected cost of finding rock there (the drive's prior of rock
// cover sets the price, riskplan.driving.options). The price is never a collision probability: the risk budget
// counts only seen rocks.
//
// Length inside (m): sum over the reference's substep segments of the segment's length where its midpoint's rover
// disc (radius r) overlaps a region (signed distance < r). Immutable; every query is a pure function.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "riskplan/geometry/shapes.hpp"

namespace riskplan::planning {

class UnknownSpace {
 public:
  UnknownSpace() = default;
  /// `regions`: the unknown polygons (or discs), m; `robot_radius` (m, > 0) the rover disc.
  UnknownSpace(std::vector<geometry::Shape> regions, double robot_radius);

  const std::vector<geometry::Shape>& regions() const { return regions_; }
  bool empty() const { return regions_.empty(); }
  double robotRadius() const { return radius_; }

  /// Does the rover disc at p overlap unknown space?
  bool overlaps(const Eigen::Vector2d& p) const;
  /// Metres of the polyline `xy` ((n, >= 2) rows of positions, row-major) along which the rover disc overlaps
  /// unknown space (header).
  template <class Rows>
  double lengthInside(const Rows& xy) const {
    double length = 0.0;
    if (regions_.empty()) return 0.0;
    for (Eigen::Index i = 0; i + 1 < xy.rows(); ++i) {
      const Eigen::Vector2d a(xy(i, 0), xy(i, 1)), b(xy(i + 1, 0), xy(i + 1, 1));
      if (overlaps(0.5 * (a + b))) length += (b - a).norm();
    }
    return length;
  }
  /// Can anything within `reach` (m) of `center` overlap region k (the bounding-disc test an update uses)?
  bool mayMeet(std::size_t k, const Eigen::Vector2d& center, double reach) const;
  /// The regions of `other` not in this set and those of this set not in `other` (same vertices, same order).
  std::vector<std::size_t> changedIn(const UnknownSpace& other) const;

 private:
  std::vector<geometry::Shape> regions_;
  std::vector<Eigen::Vector2d> centers_;  // each region's bounding disc: centre (m) ...
  std::vector<double> radii_;             // ... and radius (m)
  double radius_ = 0.0;
};

}  // namespace riskplan::planning
