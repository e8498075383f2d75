// The uncertain obstacle space of the paper ("Uncertain Obstacle Space"):
// per-obstacle clearance d_i, risk r_i, RiskMap (eq. riskmap), the CVaR
// multiplier kappa(alpha), the CVaR-inflated RiskSDF (eq. risksdf) and the
// trajectory-level joint collision risk R_traj.
//
// Units: positions and distances in metres; sigma in metres; risks unitless.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "riskplan/geometry/shapes.hpp"

namespace riskplan::risk {

using geometry::Vec2;

/// An obstacle with its nominal boundary and boundary-uncertainty scale sigma (m, > 0).
struct Obstacle {
  geometry::Shape shape;
  double sigma;
};

/// Inverse of the standard normal CDF, Phi^{-1}(p) for p in (0, 1); accurate to ~1e-15.
double inverseNormalCdf(double p);

/// CVaR multiplier of a standard normal at tail probability alpha in (0, 1):
/// kappa(alpha) = phi(Phi^{-1}(1 - alpha)) / alpha.
double cvarKappa(double alpha);

/// The obstacle set seen by a rover disc of radius `robot_radius` (m).
/// Immutable; every query is a pure function of the point. The minimum queries (minClearance, riskSdf) skip an
/// obstacle whose bounding disc (geometry::boundingDisc) shows it cannot beat the best found so far: the same
/// value, bit for bit, as the loop over every obstacle (a test holds them equal), at a fraction of its cost on
/// a map of many rocks.
class ObstacleField {
 public:
  ObstacleField(std::vector<Obstacle> obstacles, double robot_radius);

  std::size_t size() const { return obstacles_.size(); }
  const std::vector<Obstacle>& obstacles() const { return obstacles_; }
  double robotRadius() const { return robot_radius_; }

  /// d_i(p) = sdf_i(p) - r: signed clearance of the rover disc centred at p (m).
  double clearance(std::size_t i, const Vec2& p, Vec2* gradient = nullptr) const;
  /// min_i d_i(p) (m); +infinity with no obstacles. Optional gradient of the minimiser.
  double minClearance(const Vec2& p, Vec2* gradient = nullptr) const;
  /// r_i(p) = exp(-d_i(p)^2 / (2 sigma_i^2)).
  double obstacleRisk(std::size_t i, const Vec2& p) const;
  /// RiskMap(p) = 1 - prod_i (1 - r_i(p)), in [0, 1].
  double riskMap(const Vec2& p) const;
  /// RiskSDF(p) = min_i (d_i(p) - kappa sigma_i) for a precomputed kappa = cvarKappa(alpha) (m).
  double riskSdfWithKappa(const Vec2& p, double kappa) const;
  /// RiskSDF(p) at tail probability alpha in (0, 1) (m).
  double riskSdf(const Vec2& p, double alpha) const;

  /// Joint collision risk R_traj = 1 - prod_{k=1..K} (1 - RiskMap(p_k)) of a
  /// trajectory whose knot positions are the rows of `knots` (K+1, 2); the
  /// start knot (row 0) is excluded, as in the paper.
  double trajectoryRisk(const Eigen::Ref<const Eigen::MatrixX2d>& knots) const;

 private:
  /// A lower bound (m) of clearance(i, p): |p - c_i| - R_i - r, less a nanometre for rounding.
  double clearanceBound(std::size_t i, const Vec2& p) const;

  std::vector<Obstacle> obstacles_;
  std::vector<geometry::BoundingDisc> bounds_;  // one per obstacle
  double robot_radius_;
};

}  // namespace riskplan::risk
