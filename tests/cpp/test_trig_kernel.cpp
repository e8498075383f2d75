#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "riskplan/dynamics/sincos_kernel.hpp"

using riskplan::dynamics::sinCosKernel;

TEST(SinCosKernel, MatchesStdOnHeadings) {
  double worst = 0.0, at = 0.0;
  for (int i = -1000000; i <= 1000000; ++i) {
    const double x = i * 1e-4;  // [-100, 100] rad
    double s, c;
    sinCosKernel(x, &s, &c);
    const double e = std::max(std::abs(s - std::sin(x)), std::abs(c - std::cos(x)));
    if (e > worst) { worst = e; at = x; }
  }
  EXPECT_LE(worst, 2.3e-16) << "at x = " << at;
  double s, c;
  sinCosKernel(0.0, &s, &c);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(c, 1.0);
}

TEST(SinCosKernel, AccurateFarOut) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1e7, 1e7);
  for (int i = 0; i < 200000; ++i) {
    const double x = u(rng);
    double s, c;
    sinCosKernel(x, &s, &c);
    ASSERT_LE(std::abs(s - std::sin(x)), 1e-15) << x;
    ASSERT_LE(std::abs(c - std::cos(x)), 1e-15) << x;
  }
}
