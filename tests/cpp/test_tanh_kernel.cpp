#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "riskplan/dynamics/tanh_kernel.hpp"

using namespace riskplan::dynamics;

TEST(TanhKernel, MatchesStdTanhEverywhere) {
  double worst = 0.0, at = 0.0;
  for (int i = -3000000; i <= 3000000; ++i) {
    const double x = i * 1e-5;  // [-30, 30] in steps of 1e-5
    const double err = std::abs(tanhKernel(x) - std::tanh(x));
    if (err > worst) { worst = err; at = x; }
  }
  EXPECT_LE(worst, 1e-15) << "at x = " << at;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 100000; ++i) {
    const double x = u(rng) * std::pow(10.0, 150.0 * (u(rng) - 1.0) + 3.0);  // magnitudes 1e-297 .. 1e3
    EXPECT_LE(std::abs(tanhKernel(x) - std::tanh(x)), 4e-15 * std::abs(std::tanh(x))) << x;  // relative, near 0 too
  }
  for (double big : {40.0, 1e3, 1e300}) {
    EXPECT_EQ(tanhKernel(big), 1.0);
    EXPECT_EQ(tanhKernel(-big), -1.0);
  }
  EXPECT_EQ(tanhKernel(0.0), 0.0);
  EXPECT_EQ(tanhKernel(1e3), 1.0);
  EXPECT_EQ(tanhKernel(-1e3), -1.0);
}

TEST(TanhKernel, IsOddAndMonotone) {
  double prev = -1.0;
  for (int i = -200000; i <= 200000; ++i) {
    const double x = i * 1e-4;
    const double t = tanhKernel(x);
    EXPECT_EQ(t, -tanhKernel(-x)) << x;
    EXPECT_GE(t, prev - 2.3e-16) << x;  // monotone to within an ulp of 1
    prev = t;
  }
}
