#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "riskplan/planning/aorrt.hpp"
#include "riskplan/risk/cvar.hpp"

using namespace riskplan;
using geometry::Circle;
using geometry::ConvexPolygon;

namespace {

planning::Disturbances grid3x3(double l, double e) {
  planning::Disturbances W(2, 9);
  for (int i = 0; i < 9; ++i) W.col(i) << l * (i / 3 - 1), e * (i % 3 - 1);
  return W;
}

planning::PlanningProblem makeProblem(std::vector<risk::Obstacle> obstacles) {
  const auto file = dynamics::loadModelFile(std::string(RISKPLAN_SOURCE_DIR) + "/python/riskplan/models/default_model.json");
  planning::State start, goal;
  start << 0.5, 2.0, 0.0, 0.0, 0.0;
  goal << 5.5, 2.0, 0.0, 0.0, 0.0;
  return planning::PlanningProblem(dynamics::RoverModel(file), risk::ObstacleField(std::move(obstacles), 0.2),
                                   {6.0, 4.0}, start, goal, 0.3, 0.0, grid3x3(0.13, 0.5));
}

double ruCvar(const std::vector<double>& v, double alpha) {
  double best = INFINITY;
  std::vector<double> taus = v;
  taus.push_back(0.0);
  for (double t : taus) {
    double s = 0.0;
    for (double x : v) s += std::max(0.0, x - t);
    best = std::min(best, t + s / (alpha * v.size()));
  }
  return best;
}

}  // namespace

TEST(Cvar, MatchesRockafellarUryasevIncludingFractionalTail) {
  std::mt19937 rng(9);
  std::exponential_distribution<double> ex(1.0);
  for (int M : {1, 3, 9, 10, 25})
    for (double alpha : {0.05, 0.1, 0.3, 0.55, 1.0}) {
      std::vector<double> v(M);
      for (double& x : v) x = ex(rng);
      Eigen::VectorXd e = Eigen::Map<Eigen::VectorXd>(v.data(), M);
      EXPECT_NEAR(risk::empiricalCvar(e, alpha), ruCvar(v, alpha), 1e-12) << M << " " << alpha;
    }
  EXPECT_THROW(risk::empiricalCvar(Eigen::VectorXd(0), 0.1), std::invalid_argument);
  EXPECT_THROW(risk::empiricalCvar(Eigen::VectorXd::Ones(3), 1.5), std::invalid_argument);
}

TEST(EdgeEvaluator, ZeroDisturbanceTracksTheReferenceExactly) {
  auto problem = makeProblem({{Circle({3.0, 3.2}, 0.3), 0.2}});
  problem.disturbances = planning::Disturbances::Zero(2, 3);
  planning::EdgeEvaluator ev(problem, {}, 0.1);
  planning::State x0;
  x0 << 1.0, 1.5, 0.2, 0.2, 0.1;
  planning::Trajectory ref;
  ASSERT_TRUE(ev.reference(x0, {0.4, 0.5}, 15, ref));
  planning::EnsembleResult res;
  ev.track(ref, {0.4, 0.5}, res, true);
  for (int m = 0; m < 3; ++m)
    EXPECT_LT((res.tracked.middleRows(m * 16, 16) - ref).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(EdgeEvaluator, ReferenceStopsAtTheFirstInvalidSubstep) {
  auto problem = makeProblem({{ConvexPolygon({{0.9, 1.0}, {1.3, 1.0}, {1.3, 3.0}, {0.9, 3.0}}), 0.05}});
  planning::EdgeEvaluator ev(problem, {}, 0.1);
  planning::State x0;
  x0 << 0.5, 2.0, 0.0, 0.5, 0.0;
  planning::Trajectory ref;
  EXPECT_FALSE(ev.reference(x0, {0.5, 0.0}, 20, ref));
  EXPECT_LT(ref.rows(), 21);
  EXPECT_TRUE(problem.checker->inCollision(ref.bottomRows<1>().leftCols<2>().transpose()));
}

TEST(AoRrt, SeedReplayIsIdentical) {
  auto problem = makeProblem({{Circle({3.0, 2.6}, 0.3), 0.3}, {Circle({3.0, 1.4}, 0.3), 0.3}});
  planning::AoRrtOptions o;
  o.max_iterations = 800;
  o.time_limit = 600.0;  // a ceiling only: the iteration budget decides (QEMU runs this ~30x slower)
  o.seed = 5;
  planning::AoRrtPlanner a(problem, o), b(problem, o);
  const auto ra = a.plan(), rb = b.plan();
  EXPECT_EQ(a.treeNodes(), b.treeNodes());
  EXPECT_EQ(a.treeParents(), b.treeParents());
  ASSERT_EQ(ra.has_solution, rb.has_solution);
  EXPECT_EQ(ra.states, rb.states);
  EXPECT_EQ(ra.cost, rb.cost);
}

TEST(AoRrt, SolvesAndKeepsImproving) {
  auto problem = makeProblem({{Circle({3.0, 2.6}, 0.3), 0.3}, {Circle({3.0, 1.4}, 0.3), 0.3}});
  planning::AoRrtOptions o;
  o.max_iterations = 4000;
  o.time_limit = 600.0;  // a ceiling only
  o.seed = 2;
  planning::AoRrtPlanner planner(problem, o);
  const auto r = planner.plan();
  ASSERT_EQ(r.status, planning::PlanStatus::kSolved);
  EXPECT_TRUE(problem.inGoal(r.states.bottomRows<1>().transpose()));
  for (Eigen::Index i = 0; i < r.dense.rows(); ++i)
    EXPECT_TRUE(problem.checker->isValid(r.dense.row(i).segment<2>(1).transpose()));
  ASSERT_GE(r.trace.size(), 1u);
  for (std::size_t i = 1; i < r.trace.size(); ++i) EXPECT_LE(r.trace[i].cost, r.trace[i - 1].cost);
  EXPECT_NEAR(r.edge_cost.sum(), r.cost, 1e-9);
}

double minDenseClearance(const planning::PlanningProblem& p, const planning::AoRrtResult& r) {
  double c = INFINITY;
  for (Eigen::Index i = 0; i < r.dense.rows(); ++i) c = std::min(c, p.field->minClearance(r.dense.row(i).segment<2>(1).transpose()));
  return c;
}

TEST(AoRrt, KeepsItsClearanceMarginFromEveryNominalBoundary) {
  // a gap 0.5 m wider than the rover: the margin-free search brushes the rocks on some seed, the default never
  auto problem = makeProblem({{Circle({3.0, 2.75}, 0.5), 0.05}, {Circle({3.0, 1.25}, 0.5), 0.05}});
  double closest_free = INFINITY;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    planning::AoRrtOptions o;
    o.max_iterations = 3000;
    o.time_limit = 600.0;
    o.seed = seed;
    o.risk_weight = 0.0;
    const auto r = planning::AoRrtPlanner(problem, o).plan();
    ASSERT_TRUE(r.has_solution);
    EXPECT_GE(minDenseClearance(problem, r), o.clearance_margin - 1e-12);
    o.clearance_margin = 0.0;
    const auto free = planning::AoRrtPlanner(problem, o).plan();
    ASSERT_TRUE(free.has_solution);
    closest_free = std::min(closest_free, minDenseClearance(problem, free));
  }
  EXPECT_DOUBLE_EQ(planning::AoRrtOptions{}.clearance_margin, planning::kDefaultClearanceMargin);
  EXPECT_LT(closest_free, planning::kDefaultClearanceMargin);  // so the margin is what held the plans off
}

TEST(AoRrt, StartingInsideTheMarginStillPlansAndNeverComesCloser) {
  // the start is 0.02 m from a rock, inside the 0.05 m margin: the rover may leave, never approach further
  auto problem = makeProblem({{Circle({0.5, 2.52}, 0.3), 0.05}});
  const double start_clearance = problem.field->minClearance(problem.start.head<2>());
  ASSERT_NEAR(start_clearance, 0.02, 1e-12);
  EXPECT_DOUBLE_EQ(problem.holdableMargin(0.05), start_clearance);
  planning::AoRrtOptions o;
  o.max_iterations = 3000;
  o.time_limit = 600.0;
  const auto r = planning::AoRrtPlanner(problem, o).plan();
  ASSERT_TRUE(r.has_solution);
  EXPECT_GE(minDenseClearance(problem, r), start_clearance - 1e-12);
}

TEST(AoRrt, WalledOffGoalReportsNoSolutionWithinBudget) {
  auto problem = makeProblem({{ConvexPolygon({{4.5, 0.0}, {4.7, 0.0}, {4.7, 4.0}, {4.5, 4.0}}), 0.05}});
  planning::AoRrtOptions o;
  o.max_iterations = 500;  // an iteration budget: the machine's load cannot change the outcome
  o.time_limit = 300.0;
  planning::AoRrtPlanner planner(problem, o);
  const auto r = planner.plan();
  EXPECT_EQ(r.status, planning::PlanStatus::kNoSolution);
  EXPECT_FALSE(r.has_solution);
  EXPECT_EQ(r.stats.iterations, 500);
}

TEST(AoRrt, HonoursItsTimeLimit) {
  // The time limit itself is under test, so a generous margin: a loaded machine may deschedule the planner.
  auto problem = makeProblem({{ConvexPolygon({{4.5, 0.0}, {4.7, 0.0}, {4.7, 4.0}, {4.5, 4.0}}), 0.05}});
  planning::AoRrtOptions o;
  o.time_limit = 0.2;
  planning::AoRrtPlanner planner(problem, o);
  const auto r = planner.plan();
  EXPECT_EQ(r.status, planning::PlanStatus::kNoSolution);
  EXPECT_GE(r.timings.total_s, 0.2);
  EXPECT_LT(r.timings.total_s, 0.2 + 2.0);
  EXPECT_GT(r.stats.iterations, 0);
}

TEST(AoRrt, CancelStopsPlanning) {
  auto problem = makeProblem({});
  planning::AoRrtOptions o;
  o.time_limit = 30.0;
  planning::AoRrtPlanner planner(problem, o);
  int polls = 0;
  const auto r = planner.plan([&] { return ++polls >= 3; });
  EXPECT_EQ(r.status, planning::PlanStatus::kCancelled);
  EXPECT_LT(r.timings.total_s, 5.0);
}

TEST(AoRrtOptions, Validation) {
  planning::AoRrtOptions o;
  o.alpha = 0.0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  o = planning::AoRrtOptions();
  o.max_substeps = 2;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(AoRrt, GrowContinuesTheSameSearch) {
  // two grow() calls of N iterations build the very tree one plan() of 2N builds
  auto problem = makeProblem({{Circle({3.0, 2.0}, 0.5), 0.1}});
  planning::AoRrtOptions o;
  o.time_limit = 300.0;
  o.max_iterations = 1200;
  planning::AoRrtPlanner whole(problem, o);
  const auto a = whole.plan();
  o.max_iterations = 600;
  planning::AoRrtPlanner parts(problem, o);
  const auto b1 = parts.plan();
  const auto b2 = parts.grow();
  EXPECT_EQ(b1.stats.iterations, 600);
  EXPECT_EQ(b2.stats.iterations, 1200);
  ASSERT_EQ(whole.treeNodes().rows(), parts.treeNodes().rows());
  EXPECT_EQ(whole.treeNodes(), parts.treeNodes());
  EXPECT_EQ(whole.treeParents(), parts.treeParents());
  EXPECT_EQ(a.has_solution, b2.has_solution);
  if (a.has_solution) EXPECT_EQ(a.cost, b2.cost);
  EXPECT_GE(b2.timings.total_s, b1.timings.total_s);
  // clear() starts again from the seed
  parts.clear();
  const auto c1 = parts.grow();
  EXPECT_EQ(c1.stats.iterations, 600);
  EXPECT_EQ(c1.stats.nodes, b1.stats.nodes);
}

TEST(AoRrt, GrowthIsRecordedEveryThousandNodes) {
  auto problem = makeProblem({});
  planning::AoRrtOptions o;
  o.time_limit = 300.0;
  o.max_iterations = 6000;
  o.risk_weight = 0.0;
  o.goal_bias = 0.0;
  planning::AoRrtPlanner planner(problem, o);
  const auto r = planner.plan();
  ASSERT_EQ(static_cast<std::int64_t>(r.growth.size()), r.stats.nodes / 1000);
  for (std::size_t i = 0; i < r.growth.size(); ++i) {
    EXPECT_EQ(r.growth[i].nodes, 1000 * static_cast<std::int64_t>(i + 1));
    if (i) EXPECT_GT(r.growth[i].iterations, r.growth[i - 1].iterations);
  }
}
