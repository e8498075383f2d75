// Angles: the one wrapping convention of the C++ core. Its Python twin is
// riskplan.angles.wrap_angle; tests/python/test_one_definition.py holds the
// two equal.
#pragma once

#include <cmath>

namespace riskplan::geometry {

inline constexpr double kPi = 3.14159265358979323846;

/// `a` (rad) wrapped to (-pi, pi].
inline double wrapAngle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0) a += 2.0 * kPi;
  return a - kPi;
}

}  // namespace riskplan::geometry
