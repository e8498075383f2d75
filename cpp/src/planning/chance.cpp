#include "riskplan/planning/chance.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace riskplan::planning {

std::vector<NearClearance> nearClearances(const risk::ObstacleField& field,
                                          const Eigen::Ref<const Eigen::MatrixXd>& xy) {
  if (xy.cols() < 2) throw std::invalid_argument("nearClearances: expected positions (N, >= 2)");
  std::vector<NearClearance> out;
  const auto& obstacles = field.obstacles();
  for (std::size_t i = 0; i < obstacles.size(); ++i) {
    double c = std::numeric_limits<double>::infinity();
    for (Eigen::Index k = 0; k < xy.rows(); ++k) c = std::min(c, field.clearance(i, Eigen::Vector2d(xy(k, 0), xy(k, 1))));
    if (c < kNearSigmas * obstacles[i].sigma) out.push_back({static_cast<int>(i), c});
  }
  return out;
}

std::vector<NearClearance> mergeNear(const std::vector<NearClearance>& a, const std::vector<NearClearance>& b) {
  std::vector<NearClearance> out;
  out.reserve(a.size() + b.size());
  std::size_t i = 0, j = 0;
  while (i < a.size() || j < b.size()) {
    if (j == b.size() || (i < a.size() && a[i].obstacle < b[j].obstacle)) {
      out.push_back(a[i++]);
    } else if (i == a.size() || b[j].obstacle < a[i].obstacle) {
      out.push_back(b[j++]);
    } else {
      out.push_back({a[i].obstacle, std::min(a[i].clearance, b[j].clearance)});
      ++i, ++j;
    }
  }
  return out;
}

double nominalRisk(const risk::ObstacleField& field, const std::vector<NearClearance>& near) {
  const auto& obstacles = field.obstacles();
  double log_safe = 0.0;  // log prod_i Phi(c_i / sigma_i)
  for (const auto& n : near) {
    const double z = n.clearance / obstacles.at(n.obstacle).sigma;
    const double phi = 0.5 * std::erfc(-z / std::sqrt(2.0));
    if (phi <= 0.0) return 1.0;
    log_safe += std::log(phi);
  }
  return -std::expm1(log_safe);
}

double nominalRisk(const risk::ObstacleField& field, const Eigen::Ref<const Eigen::MatrixXd>& xy) {
  return nominalRisk(field, nearClearances(field, xy));
}

}  // namespace riskplan::planning
