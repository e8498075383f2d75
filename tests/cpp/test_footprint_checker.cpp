#include <gtest/gtest.h>

#include <random>

#include "riskplan/collision/footprint_checker.hpp"

using namespace riskplan;
using geometry::Circle;
using geometry::ConvexPolygon;
using geometry::Vec2;

namespace {
risk::ObstacleField field() {
  return risk::ObstacleField({{Circle({3.0, 2.6}, 0.4), 0.3},
                              {ConvexPolygon({{1.0, 0.5}, {1.8, 0.5}, {1.8, 1.1}, {1.0, 1.1}}), 0.05},
                              {ConvexPolygon({{4.0, 0.4}, {5.2, 0.8}, {4.4, 1.6}}), 0.1}},
                             0.2);
}
}  // namespace

TEST(FootprintChecker, AgreesWithAnalyticClearance) {
  const auto f = field();
  collision::FootprintChecker checker(f, {6.0, 4.0});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(0.2, 5.8), uy(0.2, 3.8);
  int collisions = 0;
  for (int k = 0; k < 5000; ++k) {
    const Vec2 p(ux(rng), uy(rng));
    const double d = f.minClearance(p);
    if (std::abs(d) < 1e-6) continue;  // touching: either answer is right
    EXPECT_EQ(checker.inCollision(p), d < 0.0) << "at " << p.transpose() << " clearance " << d;
    collisions += d < 0.0;
  }
  EXPECT_GT(collisions, 50);  // the sample did reach the obstacles
}

TEST(FootprintChecker, FclDistanceMatchesAnalyticOnSeparatedPoses) {
  const auto f = field();
  collision::FootprintChecker checker(f, {6.0, 4.0});
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(0.2, 5.8), uy(0.2, 3.8);
  int checked = 0;
  for (int k = 0; k < 3000 && checked < 300; ++k) {
    const Vec2 p(ux(rng), uy(rng));
    for (std::size_t i = 0; i < f.size(); ++i) {
      const double d = f.clearance(i, p);
      if (d < 0.05) continue;
      EXPECT_NEAR(checker.fclDistance(i, p), d, 1e-4) << "obstacle " << i << " at " << p.transpose();
      ++checked;
    }
  }
  EXPECT_GE(checked, 300);
}

TEST(FootprintChecker, WorkspaceBounds) {
  const auto f = field();
  collision::FootprintChecker checker(f, {6.0, 4.0});
  EXPECT_TRUE(checker.insideWorkspace({0.2, 0.2}));
  EXPECT_FALSE(checker.insideWorkspace({0.19, 2.0}));
  EXPECT_FALSE(checker.insideWorkspace({3.0, 3.81}));
  EXPECT_FALSE(checker.isValid({3.0, 2.6}));
  EXPECT_TRUE(checker.isValid({0.5, 2.0}));
  EXPECT_THROW(collision::FootprintChecker(f, {0.3, 4.0}), std::invalid_argument);
  EXPECT_THROW(checker.fclDistance(7, {1, 1}), std::invalid_argument);
}
