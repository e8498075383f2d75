#include "riskplan/planning/unknown_space.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace riskplan::planning {

UnknownSpace::UnknownSpace(std::vector<geometry::Shape> regions, double robot_radius)
    : regions_(std::move(regions)), radius_(robot_radius) {
  if (!(std::isfinite(robot_radius) && robot_radius > 0.0))
    throw std::invalid_argument("unknown space: robot_radius must be finite and > 0 m, got " +
                                std::to_string(robot_radius));
  centers_.resize(regions_.size());
  radii_.resize(regions_.size());
  for (std::size_t k = 0; k < regions_.size(); ++k) {
    const geometry::BoundingDisc b = geometry::boundingDisc(regions_[k]);
    centers_[k] = b.center;
    radii_[k] = b.radius;
  }
}

bool UnknownSpace::overlaps(const Eigen::Vector2d& p) const {
  for (std::size_t k = 0; k < regions_.size(); ++k) {
    if ((p - centers_[k]).norm() >= radii_[k] + radius_) continue;
    if (geometry::signedDistance(regions_[k], p) < radius_) return true;
  }
  return false;
}

bool UnknownSpace::mayMeet(std::size_t k, const Eigen::Vector2d& center, double reach) const {
  return (center - centers_.at(k)).norm() < radii_[k] + radius_ + reach + 1e-9;
}

std::vector<std::size_t> UnknownSpace::changedIn(const UnknownSpace& other) const {
  // indices into the concatenation [this regions..., other's regions...] of the regions the other set lacks
  std::vector<std::size_t> changed;
  auto in = [](const geometry::Shape& s, const std::vector<geometry::Shape>& set) {
    for (const auto& t : set)
      if (geometry::sameShape(s, t)) return true;
    return false;
  };
  for (std::size_t k = 0; k < regions_.size(); ++k)
    if (!in(regions_[k], other.regions_)) changed.push_back(k);
  for (std::size_t k = 0; k < other.regions_.size(); ++k)
    if (!in(other.regions_[k], regions_)) changed.push_back(regions_.size() + k);
  return changed;
}

}  // namespace riskplan::planning
