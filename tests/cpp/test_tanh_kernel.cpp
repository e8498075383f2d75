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
  EXPECT_LE(worst, 4e-16) << "at x = " << at;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 100000; ++i) {
    const double x = u(rng) * std::pow(10.0, 3.0 * u(rng));  // magnitudes 1e-3 .. 1e3
    EXPECT_LE(std::abs(tanhKernel(x) - std::tanh(x)), 4e-16 + 2e-16 * std::abs(std::tanh(x))) << x;
  }
  EXPECT_EQ(tanhKernel(0.0), 0.0);
  EXPECT_EQ(tanhKernel(1e3), 1.0);
  EXPECT_EQ(tanhKernel(-1e3), -1.0);
}

TEST(TanhKernel, ExpKernelIsAccurate) {
  double worst = 0.0;
  for (int i = -5000; i <= 5000; ++i) {
    const double x = i * 0.01;
    worst = std::max(worst, std::abs(expKernel(x) / std::exp(x) - 1.0));
  }
  EXPECT_LE(worst, 5e-16);
}
