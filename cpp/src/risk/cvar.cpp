#include "riskplan/risk/cvar.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

namespace riskplan::risk {

double empiricalCvar(Eigen::Ref<Eigen::VectorXd> v, double alpha) {
  const Eigen::Index M = v.size();
  if (M < 1) throw std::invalid_argument("empiricalCvar: expected at least 1 value, got 0");
  if (!(alpha > 0.0 && alpha <= 1.0))
    throw std::invalid_argument("empiricalCvar: alpha must be in (0, 1], got " + std::to_string(alpha));
  const double tail = alpha * static_cast<double>(M);
  const Eigen::Index whole = std::min<Eigen::Index>(M, static_cast<Eigen::Index>(std::floor(tail + 1e-12)));
  const double frac = std::max(0.0, tail - static_cast<double>(whole));
  const Eigen::Index needed = std::min<Eigen::Index>(M, whole + 1);
  std::partial_sort(v.data(), v.data() + needed, v.data() + M, std::greater<double>());
  double sum = 0.0;
  for (Eigen::Index j = 0; j < whole; ++j) sum += v[j];
  if (whole < M && frac > 1e-12) sum += frac * v[whole];
  return sum / tail;
}

double empiricalCvar(const Eigen::VectorXd& values, double alpha) {
  Eigen::VectorXd copy = values;
  return empiricalCvar(Eigen::Ref<Eigen::VectorXd>(copy), alpha);
}

}  // namespace riskplan::risk
