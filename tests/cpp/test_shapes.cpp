#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "riskplan/geometry/shapes.hpp"

using namespace riskplan::geometry;

namespace {
ConvexPolygon unitSquare() { return ConvexPolygon({{0, 0}, {1, 0}, {1, 1}, {0, 1}}); }
}  // namespace

TEST(Circle, SignedDistanceAndGradient) {
  Circle c({1.0, 2.0}, 0.5);
  Vec2 g;
  EXPECT_NEAR(c.signedDistance({3.0, 2.0}, &g), 1.5, 1e-15);
  EXPECT_NEAR(g.x(), 1.0, 1e-15);
  EXPECT_NEAR(c.signedDistance({1.0, 2.0}), -0.5, 1e-15);
  EXPECT_THROW(Circle({0, 0}, 0.0), std::invalid_argument);
  EXPECT_THROW(Circle({0, 0}, -1.0), std::invalid_argument);
  EXPECT_THROW(Circle({NAN, 0}, 1.0), std::invalid_argument);
}

TEST(ConvexPolygon, StoresCounterClockwiseEitherOrder) {
  ConvexPolygon cw({{0, 0}, {0, 1}, {1, 1}, {1, 0}});
  const auto& v = cw.vertices();
  double area2 = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const auto& a = v[i];
    const auto& b = v[(i + 1) % v.size()];
    area2 += a.x() * b.y() - a.y() * b.x();
  }
  EXPECT_GT(area2, 0.0);
  EXPECT_NEAR(cw.signedDistance({0.5, 0.5}), -0.5, 1e-15);
}

TEST(ConvexPolygon, SignedDistanceRegions) {
  const auto sq = unitSquare();
  EXPECT_NEAR(sq.signedDistance({0.5, 0.5}), -0.5, 1e-15);   // centre
  EXPECT_NEAR(sq.signedDistance({0.5, 0.9}), -0.1, 1e-15);   // inside near top
  EXPECT_NEAR(sq.signedDistance({2.0, 0.5}), 1.0, 1e-15);    // edge region
  EXPECT_NEAR(sq.signedDistance({2.0, 2.0}), std::sqrt(2.0), 1e-15);  // vertex region
  EXPECT_NEAR(sq.signedDistance({1.0, 0.3}), 0.0, 1e-15);    // boundary
}

TEST(ConvexPolygon, GradientMatchesFiniteDifferences) {
  ConvexPolygon tri({{0, 0}, {2, 0}, {0.7, 1.5}});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 3.0);
  for (int k = 0; k < 200; ++k) {
    Vec2 p(u(rng), u(rng)), g;
    tri.signedDistance(p, &g);
    const double h = 1e-6;
    Vec2 fd((tri.signedDistance(p + Vec2(h, 0)) - tri.signedDistance(p - Vec2(h, 0))) / (2 * h),
            (tri.signedDistance(p + Vec2(0, h)) - tri.signedDistance(p - Vec2(0, h))) / (2 * h));
    EXPECT_LT((fd - g).norm(), 1e-5) << "at " << p.transpose();
  }
}

TEST(ConvexPolygon, RejectsBadPolygons) {
  EXPECT_THROW(ConvexPolygon({{0, 0}, {1, 0}}), std::invalid_argument);
  EXPECT_THROW(ConvexPolygon({{0, 0}, {1, 0}, {1, 0}, {0, 1}}), std::invalid_argument);      // repeated
  EXPECT_THROW(ConvexPolygon({{0, 0}, {1, 0}, {2, 0}, {1, 1}}), std::invalid_argument);      // collinear
  EXPECT_THROW(ConvexPolygon({{0, 0}, {1, 1}, {1, 0}, {0, 1}}), std::invalid_argument);      // bow tie
  EXPECT_THROW(ConvexPolygon({{0, 0}, {2, 0}, {1, 0.5}, {2, 2}, {0, 2}}), std::invalid_argument);  // dent
  EXPECT_THROW(ConvexPolygon({{0, 0}, {1, 0}, {NAN, 1}}), std::invalid_argument);
  EXPECT_NE(convexPolygonProblem({{0, 0}, {1, 1}, {1, 0}, {0, 1}}).find("self-intersecting"), std::string::npos);
  EXPECT_NE(convexPolygonProblem({{0, 0}, {2, 0}, {1, 0.5}, {2, 2}, {0, 2}}).find("non-convex"), std::string::npos);
  EXPECT_EQ(convexPolygonProblem({{0, 0}, {1, 0}, {0, 1}}), "");
}

TEST(ConvexPolygon, PentagramIsSelfIntersecting) {
  std::vector<Vec2> star;
  for (int i = 0; i < 5; ++i) {
    const double a = 2.0 * M_PI * (2 * i) / 5.0;
    star.emplace_back(std::cos(a), std::sin(a));
  }
  EXPECT_NE(convexPolygonProblem(star).find("self-intersecting"), std::string::npos);
}

TEST(BoundingDisc, ContainsTheShapeSoItsDistanceIsALowerBound) {
  const ConvexPolygon poly({{1.0, 0.5}, {1.8, 0.4}, {2.1, 1.1}, {1.2, 1.3}});
  const Circle circle({3.0, 2.6}, 0.4);
  for (const Shape& s : {Shape(poly), Shape(circle)}) {
    const BoundingDisc b = boundingDisc(s);
    for (int i = 0; i < 400; ++i) {
      const Vec2 p(-1.0 + 0.013 * i, 3.5 - 0.011 * i);
      EXPECT_GE(signedDistance(s, p), (p - b.center).norm() - b.radius - 1e-12);
    }
  }
  const BoundingDisc c = boundingDisc(Shape(circle));
  EXPECT_EQ(c.center, circle.center());
  EXPECT_EQ(c.radius, circle.radius());
  for (const Vec2& v : poly.vertices()) EXPECT_LE((v - boundingDisc(Shape(poly)).center).norm(),
                                                  boundingDisc(Shape(poly)).radius + 1e-15);
}
