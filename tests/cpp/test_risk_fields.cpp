#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "riskplan/risk/risk_fields.hpp"

using namespace riskplan::risk;
using riskplan::geometry::Circle;
using riskplan::geometry::ConvexPolygon;
using riskplan::geometry::Vec2;

namespace {
ObstacleField twoObstacles() {
  return ObstacleField({{Circle({3.0, 2.6}, 0.4), 0.3},
                        {ConvexPolygon({{1.0, 0.5}, {1.8, 0.5}, {1.8, 1.1}, {1.0, 1.1}}), 0.05}},
                       0.2);
}
}  // namespace

TEST(Kappa, KnownValues) {
  // phi(Phi^{-1}(0.95)) / 0.05 = 2.0627128075...
  EXPECT_NEAR(cvarKappa(0.05), 2.062712807507, 1e-11);
  // alpha = 0.5: phi(0) / 0.5 = 2 / sqrt(2 pi)
  EXPECT_NEAR(cvarKappa(0.5), 2.0 / std::sqrt(2.0 * M_PI), 1e-14);
  EXPECT_THROW(cvarKappa(0.0), std::invalid_argument);
  EXPECT_THROW(cvarKappa(1.0), std::invalid_argument);
}

TEST(Kappa, InverseCdfRoundTrip) {
  for (double p : {1e-12, 1e-6, 0.01, 0.02425, 0.3, 0.5, 0.77, 0.975, 0.999999}) {
    const double z = inverseNormalCdf(p);
    EXPECT_NEAR(0.5 * std::erfc(-z / std::sqrt(2.0)), p, 1e-14 + 1e-12 * p) << p;
  }
}

TEST(Kappa, DecreasesWithAlpha) {
  double prev = INFINITY;
  for (double a = 0.01; a < 1.0; a += 0.01) {
    const double k = cvarKappa(a);
    EXPECT_LT(k, prev);
    prev = k;
  }
}

TEST(RiskMap, BoundsAndPeakOnBoundary) {
  const auto f = twoObstacles();
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> ux(0.0, 6.0), uy(0.0, 4.0);
  for (int k = 0; k < 2000; ++k) {
    const double r = f.riskMap({ux(rng), uy(rng)});
    EXPECT_GE(r, 0.0);
    EXPECT_LE(r, 1.0);
  }
  // Disc tangent to the circle: d = 0, r_1 = 1, RiskMap = 1.
  EXPECT_NEAR(f.riskMap({3.0 + 0.6, 2.6}), 1.0, 1e-12);
}

TEST(RiskMap, FusionFormula) {
  const auto f = twoObstacles();
  const Vec2 p(2.2, 1.6);
  const double r0 = f.obstacleRisk(0, p), r1 = f.obstacleRisk(1, p);
  EXPECT_NEAR(f.riskMap(p), 1.0 - (1.0 - r0) * (1.0 - r1), 1e-15);
  const double d0 = f.clearance(0, p);
  EXPECT_NEAR(r0, std::exp(-d0 * d0 / (2 * 0.09)), 1e-15);
}

TEST(RiskSdf, InflatesByKappaSigma) {
  const auto f = twoObstacles();
  const Vec2 p(4.5, 3.5);
  const double k = cvarKappa(0.1);
  const double expected = std::min(f.clearance(0, p) - k * 0.3, f.clearance(1, p) - k * 0.05);
  EXPECT_NEAR(f.riskSdf(p, 0.1), expected, 1e-15);
}

TEST(TrajectoryRisk, SkipsStartKnot) {
  const auto f = twoObstacles();
  Eigen::MatrixX2d knots(3, 2);
  knots << 3.6, 2.6,  // on the risky boundary: excluded as the start knot
      5.5, 3.8, 5.0, 0.4;
  const double a = f.riskMap(knots.row(1).transpose()), b = f.riskMap(knots.row(2).transpose());
  EXPECT_NEAR(f.trajectoryRisk(knots), 1.0 - (1 - a) * (1 - b), 1e-15);
  EXPECT_LT(f.trajectoryRisk(knots), 0.5);
}

TEST(ObstacleField, RejectsBadParameters) {
  EXPECT_THROW(ObstacleField({}, 0.0), std::invalid_argument);
  EXPECT_THROW(ObstacleField({{Circle({0, 0}, 1.0), 0.0}}, 0.2), std::invalid_argument);
  EXPECT_TRUE(std::isinf(ObstacleField({}, 0.2).minClearance({1, 1})));
}

namespace {
// A drive-like map: 40 rocks, circles and random convex polygons (the hull of a few points), sigma 0.02-0.3 m.
ObstacleField manyRocks(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(0.0, 10.0), y(0.0, 6.0), r(0.05, 0.5), s(0.02, 0.3), a(0.0, 6.283185307);
  std::vector<Obstacle> obstacles;
  for (int k = 0; k < 40; ++k) {
    const Vec2 c(x(rng), y(rng));
    if (k % 2 == 0) {
      obstacles.push_back({Circle(c, r(rng)), s(rng)});
      continue;
    }
    std::vector<Vec2> v;   // a regular-ish polygon: increasing angles, random radii within a band
    const int n = 3 + k % 6;
    const double base = r(rng);
    for (int i = 0; i < n; ++i) {
      const double t = 6.283185307 * (i + 0.3 * (a(rng) / 6.283185307)) / n;
      v.emplace_back(c + base * Vec2(std::cos(t), std::sin(t)));
    }
    obstacles.push_back({ConvexPolygon(v), s(rng)});
  }
  return ObstacleField(std::move(obstacles), 0.2);
}
}  // namespace

TEST(ObstacleField, SkippingFarObstaclesGivesTheFullLoopsValueBitForBit) {
  // the queries skip obstacles by their bounding discs; the value must be the loop over every obstacle's, exactly
  for (unsigned seed : {1u, 2u, 3u}) {
    const ObstacleField field = manyRocks(seed);
    std::mt19937 rng(100 + seed);
    std::uniform_real_distribution<double> x(-1.0, 11.0), y(-1.0, 7.0);
    for (int q = 0; q < 2000; ++q) {
      const Vec2 p(x(rng), y(rng));
      for (double kappa : {0.0, 2.665, 10.0}) {
        double full = std::numeric_limits<double>::infinity();
        for (std::size_t i = 0; i < field.size(); ++i)
          full = std::min(full, field.clearance(i, p) - kappa * field.obstacles()[i].sigma);
        ASSERT_EQ(field.riskSdfWithKappa(p, kappa), full) << "seed " << seed << " point " << p.transpose();
      }
      double full = std::numeric_limits<double>::infinity();
      Vec2 g_full = Vec2::Zero(), g_i, g;
      for (std::size_t i = 0; i < field.size(); ++i) {
        const double d = field.clearance(i, p, &g_i);
        if (d < full) {
          full = d;
          g_full = g_i;
        }
      }
      ASSERT_EQ(field.minClearance(p, &g), full);
      ASSERT_EQ(field.minClearance(p), full);
      ASSERT_EQ(g, g_full);
    }
  }
}
