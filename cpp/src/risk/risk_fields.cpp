#include "riskplan/risk/risk_fields.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "riskplan/geometry/angles.hpp"

namespace riskplan::risk {
namespace {

using geometry::kPi;

double normalPdf(double z) { return std::exp(-0.5 * z * z) / std::sqrt(2.0 * kPi); }
double normalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// Acklam's rational approximation (relative error ~1e-9), the starting point
// for two Newton steps on Phi(z) = p that bring it to machine precision.
double acklam(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double p_low = 0.02425;
  if (p < p_low) {
    const double q = std::sqrt(-2.0 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  }
  if (p > 1.0 - p_low) return -acklam(1.0 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
}

}  // namespace

double inverseNormalCdf(double p) {
  if (!(p > 0.0 && p < 1.0))
    throw std::invalid_argument("inverseNormalCdf: p must be in (0, 1), got " + std::to_string(p));
  double z = acklam(p);
  for (int i = 0; i < 2; ++i) {
    // Newton on Phi(z) - p, written on the tail that keeps precision.
    const double err = z < 0 ? normalCdf(z) - p : (1.0 - p) - normalCdf(-z);
    z -= err / normalPdf(z);
  }
  return z;
}

double cvarKappa(double alpha) {
  if (!(alpha > 0.0 && alpha < 1.0))
    throw std::invalid_argument("alpha must be in (0, 1), got " + std::to_string(alpha));
  return normalPdf(inverseNormalCdf(1.0 - alpha)) / alpha;
}

ObstacleField::ObstacleField(std::vector<Obstacle> obstacles, double robot_radius)
    : obstacles_(std::move(obstacles)), robot_radius_(robot_radius) {
  if (!(std::isfinite(robot_radius) && robot_radius > 0.0))
    throw std::invalid_argument("robot radius must be finite and > 0, got " + std::to_string(robot_radius));
  for (std::size_t i = 0; i < obstacles_.size(); ++i)
    if (!(std::isfinite(obstacles_[i].sigma) && obstacles_[i].sigma > 0.0))
      throw std::invalid_argument("obstacle " + std::to_string(i) + ": sigma must be finite and > 0, got " +
                                  std::to_string(obstacles_[i].sigma));
  bounds_.reserve(obstacles_.size());
  for (const auto& o : obstacles_) bounds_.push_back(geometry::boundingDisc(o.shape));
}

double ObstacleField::clearanceBound(std::size_t i, const Vec2& p) const {
  // signedDistance >= |p - c| - R exactly; the nanometre covers the rounding of either side, so a skipped
  // obstacle's clearance is never below the bound
  return (p - bounds_[i].center).norm() - bounds_[i].radius - robot_radius_ - 1e-9;
}

double ObstacleField::clearance(std::size_t i, const Vec2& p, Vec2* gradient) const {
  return geometry::signedDistance(obstacles_.at(i).shape, p, gradient) - robot_radius_;
}

double ObstacleField::minClearance(const Vec2& p, Vec2* gradient) const {
  double best = std::numeric_limits<double>::infinity();
  Vec2 g_i;
  if (gradient) gradient->setZero();
  for (std::size_t i = 0; i < obstacles_.size(); ++i) {
    if (clearanceBound(i, p) >= best) continue;   // cannot be below best: the loop's choice is unchanged
    const double d = clearance(i, p, gradient ? &g_i : nullptr);
    if (d < best) {
      best = d;
      if (gradient) *gradient = g_i;
    }
  }
  return best;
}

double ObstacleField::obstacleRisk(std::size_t i, const Vec2& p) const {
  const double d = clearance(i, p);
  const double s = obstacles_[i].sigma;
  return std::exp(-d * d / (2.0 * s * s));
}

double ObstacleField::riskMap(const Vec2& p) const {
  double survive = 1.0;
  for (std::size_t i = 0; i < obstacles_.size(); ++i) survive *= 1.0 - obstacleRisk(i, p);
  return 1.0 - survive;
}

double ObstacleField::riskSdfWithKappa(const Vec2& p, double kappa) const {
  // the obstacle with the lowest bound first (usually the nearest), then only those whose bound may beat it
  const std::size_t n = obstacles_.size();
  if (n == 0) return std::numeric_limits<double>::infinity();
  std::size_t first = 0;
  double first_bound = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    const double b = clearanceBound(i, p) - kappa * obstacles_[i].sigma;
    if (b < first_bound) {
      first_bound = b;
      first = i;
    }
  }
  double best = clearance(first, p) - kappa * obstacles_[first].sigma;
  for (std::size_t i = 0; i < n; ++i) {
    if (i == first || clearanceBound(i, p) - kappa * obstacles_[i].sigma >= best) continue;
    best = std::min(best, clearance(i, p) - kappa * obstacles_[i].sigma);
  }
  return best;
}

double ObstacleField::riskSdf(const Vec2& p, double alpha) const { return riskSdfWithKappa(p, cvarKappa(alpha)); }

double ObstacleField::trajectoryRisk(const Eigen::Ref<const Eigen::MatrixX2d>& knots) const {
  if (knots.rows() < 1) throw std::invalid_argument("trajectoryRisk: expected at least 1 knot, got 0");
  double survive = 1.0;
  for (Eigen::Index k = 1; k < knots.rows(); ++k) survive *= 1.0 - riskMap(knots.row(k).transpose());
  return 1.0 - survive;
}

}  // namespace riskplan::risk
