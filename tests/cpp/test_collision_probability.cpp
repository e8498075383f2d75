// planning::collisionProbability: the quadrature weights, the limits (far from every obstacle, through one),
// the closed form of one obstacle under a spread of zero width, and its input checks.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "riskplan/planning/collision_probability.hpp"
#include "riskplan/risk/risk_fields.hpp"

using namespace riskplan;
using geometry::Circle;

namespace {

planning::PlanningProblem makeProblem(std::vector<risk::Obstacle> obstacles) {
  const auto file = dynamics::loadModelFile(std::string(RISKPLAN_SOURCE_DIR) + "/python/riskplan/models/default_model.json");
  planning::State start, goal;
  start << 0.5, 2.0, 0.0, 0.0, 0.0;
  goal << 5.5, 2.0, 0.0, 0.0, 0.0;
  planning::Disturbances W(2, 1);
  W << 0.0, 0.0;
  return planning::PlanningProblem(dynamics::RoverModel(file), risk::ObstacleField(std::move(obstacles), 0.2),
                                   {6.0, 4.0}, start, goal, 0.3, 0.0, W);
}

/// The rover's own nominal rollout of a held command from the start: a dense reference its model can follow.
planning::DenseTrajectory straightPlan(const planning::PlanningProblem& p, int steps) {
  planning::DenseTrajectory d(steps + 1, 6);
  dynamics::State x = p.start;
  x[3] = 0.25;  // already at the held speed
  const double dt = p.model.params().dt;
  for (int i = 0; i <= steps; ++i) {
    d.row(i) << i * dt, x.transpose();
    x = p.model.step(x, {0.25, 0.0}, dynamics::Disturbance::Zero());
  }
  return d;
}

planning::TrackingSpread spread(double half_l, double half_e, int n = 3) {
  planning::TrackingSpread s;
  s.linear << -half_l, half_l;
  s.angular << -half_e, half_e;
  s.n_linear = s.n_angular = n;
  return s;
}

double phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

}  // namespace

TEST(CollisionProbability, GaussianWeightsOverTheBox) {
  const auto p = makeProblem({{Circle({3.0, 3.3}, 0.3), 0.05}});
  const auto d = straightPlan(p, 200);
  const auto r = planning::collisionProbability(p, {}, d, spread(0.05, 0.2));
  ASSERT_EQ(r.weights.size(), 9);
  EXPECT_NEAR(r.weights.sum(), 1.0, 1e-12);
  const double z = risk::inverseNormalCdf(0.975);
  // a corner sits at +-z sigma on both axes, the centre at 0: density ratio exp(-z^2)
  EXPECT_NEAR(r.weights[0] / r.weights[4], std::exp(-z * z), 1e-12);
  EXPECT_NEAR(r.weights[1] / r.weights[4], std::exp(-0.5 * z * z), 1e-12);
  EXPECT_DOUBLE_EQ(r.nodes(0, 0), -0.05);
  EXPECT_DOUBLE_EQ(r.nodes(1, 2), 0.2);
  EXPECT_GE(r.worst, r.probability);
}

TEST(CollisionProbability, FarFromEveryObstacleIsZeroAndThroughOneIsOne) {
  const auto far = makeProblem({{Circle({3.0, 3.6}, 0.2), 0.02}});
  EXPECT_LT(planning::collisionProbability(far, {}, straightPlan(far, 200), spread(0.05, 0.2)).probability, 1e-12);
  // the obstacle straddles the path (the problem only checks the start): it collides for sure
  const auto through = makeProblem({{Circle({1.8, 2.0}, 0.3), 0.05}});
  EXPECT_GT(planning::collisionProbability(through, {}, straightPlan(through, 200), spread(0.05, 0.2)).probability,
            1.0 - 1e-9);
}

TEST(CollisionProbability, ZeroSpreadIsTheClosedFormOfEachObstacle) {
  // two obstacles beside the path: with no spread the rover follows one path, and the boundaries are independent
  const auto p = makeProblem({{Circle({2.5, 2.62}, 0.3), 0.1}, {Circle({4.0, 1.45}, 0.25), 0.03}});
  const auto d = straightPlan(p, 200);
  const auto r = planning::collisionProbability(p, {}, d, spread(0.0, 0.0, 1));
  ASSERT_EQ(r.clearance.rows(), 1);
  const auto tracked = planning::trackReference(p.model, {}, d, planning::slipAdjustedFeedforward(p.model, d),
                                                dynamics::Disturbance::Zero());
  double c0 = INFINITY, c1 = INFINITY;
  for (Eigen::Index t = 0; t < tracked.rows(); ++t) {
    c0 = std::min(c0, p.field->clearance(0, tracked.row(t).head<2>().transpose()));
    c1 = std::min(c1, p.field->clearance(1, tracked.row(t).head<2>().transpose()));
  }
  EXPECT_NEAR(r.clearance(0, 0), c0, 1e-15);
  EXPECT_NEAR(r.clearance(0, 1), c1, 1e-15);
  EXPECT_GT(c0, 0.05);
  EXPECT_GT(c1, 0.0);
  EXPECT_NEAR(r.probability, 1.0 - phi(c0 / 0.1) * phi(c1 / 0.03), 1e-12);
  EXPECT_GT(r.probability, 0.05);  // a case that can fail: both terms matter
}

TEST(CollisionProbability, RejectsBadInput) {
  const auto p = makeProblem({});
  auto d = straightPlan(p, 10);
  planning::TrackingSpread bad = spread(0.05, 0.2);
  bad.confidence = 1.0;
  EXPECT_THROW(planning::collisionProbability(p, {}, d, bad), std::invalid_argument);
  bad = spread(0.05, 0.2);
  bad.linear << 0.1, -0.1;
  EXPECT_THROW(planning::collisionProbability(p, {}, d, bad), std::invalid_argument);
  d(5, 0) += 0.01;  // rows no longer one model step apart
  EXPECT_THROW(planning::collisionProbability(p, {}, d, spread(0.05, 0.2)), std::invalid_argument);
  EXPECT_THROW(planning::collisionProbability(p, {}, d.topRows(1), spread(0.05, 0.2)), std::invalid_argument);
}
