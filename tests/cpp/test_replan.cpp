// AO-RRT that replans (planning/aorrt.hpp): the same plan on any thread count,
// resumable across batch boundaries, a tree re-rooted where the committed
// prefix ends, and a tree re-checked against new obstacles whose kept edges
// are valid and whose costs are honest (each checked here independently, by
// re-simulating and re-tracking every kept edge from scratch); the thread
// pool and the plan service.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "riskplan/planning/risk_budget.hpp"
#include "riskplan/service/plan_service.hpp"
#include "riskplan/planning/aorrt.hpp"
#include "riskplan/planning/path_score.hpp"
#include "riskplan/planning/unknown_space.hpp"
#include "riskplan/planning/thread_pool.hpp"

using namespace riskplan;
using geometry::Circle;

namespace {

planning::Disturbances grid3x3(double l, double e) {
  planning::Disturbances W(2, 9);
  for (int i = 0; i < 9; ++i) W.col(i) << l * (i / 3 - 1), e * (i % 3 - 1);
  return W;
}

std::string modelPath() { return std::string(RISKPLAN_SOURCE_DIR) + "/python/riskplan/models/default_model.json"; }

planning::PlanningProblem makeProblem(std::vector<risk::Obstacle> obstacles) {
  planning::State start, goal;
  start << 0.5, 2.0, 0.0, 0.0, 0.0;
  goal << 5.5, 2.0, 0.0, 0.0, 0.0;
  return planning::PlanningProblem(dynamics::RoverModel(dynamics::loadModelFile(modelPath())),
                                   risk::ObstacleField(std::move(obstacles), 0.2), {6.0, 4.0}, start, goal, 0.3, 0.0,
                                   grid3x3(0.13, 0.5));
}

std::vector<risk::Obstacle> rocks() { return {{Circle({3.0, 2.0}, 0.5), 0.1}, {Circle({1.8, 3.2}, 0.3), 0.05}}; }

planning::AoRrtOptions options(std::int64_t iterations, int threads = 1, std::uint64_t seed = 1) {
  planning::AoRrtOptions o;
  o.max_iterations = iterations;
  o.time_limit = 600.0;
  o.seed = seed;
  o.threads = threads;
  o.risk_weight = 50.0;
  o.alpha = 0.05;
  return o;
}

/// Every node's edge re-simulated from its parent and re-tracked under M on `problem` from scratch: the reference
/// is valid with the margin and ends at the node's state, and the node's cost is its parent's plus the edge's.
void expectHonestTree(const planning::AoRrtPlanner& planner, const planning::PlanningProblem& problem,
                      const planning::AoRrtOptions& o) {
  const auto nodes = planner.treeNodes();
  const auto parents = planner.treeParents();
  const auto controls = planner.treeControls();
  const auto substeps = planner.treeSubsteps();
  const auto edge_costs = planner.treeEdgeCosts();
  planning::EdgeEvaluator ev(problem, o.control, o.alpha, problem.holdableMargin(o.clearance_margin));
  planning::Trajectory ref;
  planning::EnsembleResult ens;
  ASSERT_EQ(parents[0], -1);
  EXPECT_EQ(nodes(0, 5), 0.0);
  for (Eigen::Index i = 1; i < nodes.rows(); ++i) {
    const int p = parents[i];
    ASSERT_GE(p, 0);
    ASSERT_LT(p, i);  // parents before children
    const planning::State from = nodes.row(p).head<5>().transpose();
    const planning::Control u = controls.row(i).transpose();
    ASSERT_TRUE(ev.reference(from, u, substeps[i], ref)) << "node " << i << ": its edge now meets an obstacle";
    EXPECT_LE((ref.row(substeps[i]) - nodes.row(i).head<5>()).cwiseAbs().maxCoeff(), 1e-12) << "node " << i;
    ev.track(ref, u, ens);
    const double cost = planning::edgeCost(o, u, substeps[i] * problem.model.params().dt, ens.cvar,
                                           problem.unknown->lengthInside(ref));
    EXPECT_NEAR(edge_costs[i], cost, 1e-12 * std::max(1.0, cost)) << "node " << i << ": a stale edge cost";
    EXPECT_NEAR(nodes(i, 5), nodes(p, 5) + edge_costs[i], 1e-9 * std::max(1.0, nodes(i, 5))) << "node " << i;
  }
}

/// Each node's path from the root re-simulated from the tree's controls (the root's state first): its nominal
/// boundary risk P_nom, from scratch, for every node.
std::vector<double> nodeNominalRisks(const planning::AoRrtPlanner& planner, const planning::PlanningProblem& problem) {
  const auto nodes = planner.treeNodes();
  const auto parents = planner.treeParents();
  const auto controls = planner.treeControls();
  const auto substeps = planner.treeSubsteps();
  std::vector<std::vector<planning::NearClearance>> near(nodes.rows());
  std::vector<double> out(nodes.rows(), 0.0);
  for (Eigen::Index i = 1; i < nodes.rows(); ++i) {
    planning::State x = nodes.row(parents[i]).head<5>().transpose();
    Eigen::MatrixXd xy(substeps[i] + 1, 2);
    xy.row(0) = x.head<2>().transpose();
    for (int k = 1; k <= substeps[i]; ++k) {
      x = problem.model.step(x, controls.row(i).transpose(), dynamics::Disturbance::Zero());
      xy.row(k) = x.head<2>().transpose();
    }
    near[i] = planning::mergeNear(near[parents[i]], planning::nearClearances(*problem.field, xy));
    out[i] = planning::nominalRisk(*problem.field, near[i]);
  }
  return out;
}

double normalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

}  // namespace

TEST(Chance, NominalRiskIsOneMinusTheProductOfEachObstaclesPhi) {
  const risk::ObstacleField field({{Circle({1.0, 0.0}, 0.3), 0.1}, {Circle({0.0, 1.5}, 0.2), 0.05},
                                   {Circle({5.0, 5.0}, 0.2), 0.05}},  // far: beyond 6 sigma, left out
                                  0.2);
  Eigen::MatrixXd xy(3, 2);
  xy << 0.0, 0.0, 0.2, 0.3, 0.0, 0.9;
  const double c0 = std::min({std::hypot(1.0, 0.0), std::hypot(0.8, 0.3), std::hypot(1.0, 0.9)}) - 0.3 - 0.2;
  const double c1 = std::min({1.5, std::hypot(0.2, 1.2), 0.6}) - 0.2 - 0.2;
  const double expected = 1.0 - normalCdf(c0 / 0.1) * normalCdf(c1 / 0.05);
  EXPECT_NEAR(planning::nominalRisk(field, xy), expected, 1e-14);
  const auto near = planning::nearClearances(field, xy);
  ASSERT_EQ(near.size(), 2u);  // the far rock adds less than 1e-9
  // split anywhere, the parts' summaries merged give the whole path's
  EXPECT_NEAR(planning::nominalRisk(field, planning::mergeNear(planning::nearClearances(field, xy.topRows(2)),
                                                               planning::nearClearances(field, xy.bottomRows(2)))),
              expected, 1e-14);
  EXPECT_EQ(planning::nominalRisk(field, Eigen::MatrixXd::Constant(1, 2, 8.0)), 0.0);
}

TEST(Chance, ABudgetPrunesEveryBranchAboveItAndStaysExactThroughReplanning) {
  const auto problem = makeProblem(rocks());
  auto o = options(6000);
  o.chance_bound = 0.02;
  planning::AoRrtPlanner planner(problem, o);
  const auto first = planner.plan();
  EXPECT_GT(first.stats.chance_pruned, 0);
  auto check = [&](const planning::PlanningProblem& p) {
    for (double r : nodeNominalRisks(planner, p)) EXPECT_LE(r, o.chance_bound + 1e-12);
  };
  check(problem);
  ASSERT_TRUE(first.has_solution);  // the wide way round meets the budget
  {
    EXPECT_LE(first.nominal_risk, o.chance_bound);
    // a new rock beside the path: every node that now breaks the budget is gone, the rest are exact
    const Eigen::Vector2d mid = first.dense.row(first.dense.rows() / 2).segment<2>(1).transpose();
    std::vector<risk::Obstacle> changed = {rocks()[0], rocks()[1], {Circle(mid + Eigen::Vector2d(0.0, 0.45), 0.1), 0.1}};
    const risk::ObstacleField field(changed, 0.2);
    planner.updateObstacles(field);
    auto updated = problem;
    updated.field = std::make_shared<const risk::ObstacleField>(field);
    updated.checker = std::make_shared<const collision::FootprintChecker>(field, problem.workspace);
    check(updated);
    expectHonestTree(planner, updated, o);
    // advance: the driven prefix no longer counts
    const auto now = planner.result();
    ASSERT_TRUE(now.has_solution);
    ASSERT_GE(now.controls.rows(), 2);
    {
      planner.advance(now.states.row(1).transpose(), now.durations[0]);
      auto moved = updated;
      moved.start = now.states.row(1).transpose();
      check(moved);
    }
  }
  // without a budget the same search keeps branches above it
  auto off = options(3000);
  planning::AoRrtPlanner free(problem, off);
  free.plan();
  const auto risks = nodeNominalRisks(free, problem);
  EXPECT_GT(*std::max_element(risks.begin(), risks.end()), o.chance_bound);
  EXPECT_EQ(free.result().stats.chance_pruned, 0);
}

TEST(ThreadPool, VisitsEveryIndexOnceAndRethrows) {
  planning::ThreadPool pool(3);
  EXPECT_EQ(pool.size(), 3);
  for (int n : {0, 1, 7, 1000}) {
    std::vector<std::atomic<int>> seen(n);
    std::set<int> workers;
    std::mutex m;
    pool.parallelFor(n, [&](int i, int w) {
      seen[i].fetch_add(1);
      std::lock_guard<std::mutex> lock(m);
      workers.insert(w);
    });
    for (int i = 0; i < n; ++i) EXPECT_EQ(seen[i].load(), 1);
    for (int w : workers) EXPECT_TRUE(w >= 0 && w < 3);
  }
  EXPECT_THROW(pool.parallelFor(50, [](int i, int) { if (i == 17) throw std::runtime_error("17"); }),
               std::runtime_error);
  std::atomic<int> after{0};
  pool.parallelFor(10, [&](int, int) { after.fetch_add(1); });  // still usable
  EXPECT_EQ(after.load(), 10);
  EXPECT_THROW(planning::ThreadPool(0), std::invalid_argument);
}

TEST(Replan, TheSamePlanOnAnyThreadCountAndAcrossBatchBoundaries) {
  const auto problem = makeProblem(rocks());
  planning::AoRrtPlanner one(problem, options(1500, 1)), four(problem, options(1500, 4));
  const auto a = one.plan(), b = four.plan();
  EXPECT_EQ(b.threads, 4);
  ASSERT_TRUE(a.has_solution);
  EXPECT_EQ(a.cost, b.cost);
  EXPECT_EQ(one.treeNodes(), four.treeNodes());
  // 700 + 800 iterations (neither a multiple of the batch) build what 1500 build
  planning::AoRrtPlanner split(problem, options(700, 2));
  split.plan();
  split.setOptions(options(800, 2));
  split.grow();
  EXPECT_EQ(split.treeNodes(), one.treeNodes());
}

TEST(Replan, AdvanceToAKnotKeepsItsSubtreeWithRebasedCosts) {
  const auto problem = makeProblem(rocks());
  const auto o = options(3000);
  planning::AoRrtPlanner planner(problem, o);
  const auto before = planner.plan();
  ASSERT_TRUE(before.has_solution);
  ASSERT_GE(before.controls.rows(), 3);
  const double t = before.durations.head(2).sum();  // the second knot
  const planning::State x = before.states.row(2).transpose();
  const auto report = planner.advance(x, t);
  EXPECT_TRUE(report.reconnected);
  EXPECT_GT(report.kept, 1);
  EXPECT_EQ(report.kept + report.dropped, before.stats.nodes);
  ASSERT_TRUE(report.has_solution);
  const auto after = planner.result();
  EXPECT_EQ(after.states.row(0), before.states.row(2));
  // the rest of the old best path is kept, its cost re-based on the new root
  EXPECT_NEAR(after.cost, before.cost - before.edge_cost.head(2).sum(), 1e-9);
  EXPECT_EQ(after.states.bottomRows(1), before.states.bottomRows(1));
  auto moved = problem;
  moved.start = x;
  expectHonestTree(planner, moved, o);
  // the kept tree grows on
  planning::AoRrtOptions more = o;
  more.max_iterations = 500;
  planner.setOptions(more);
  const auto grown = planner.grow();
  EXPECT_LE(grown.cost, after.cost);
  expectHonestTree(planner, moved, o);
}

TEST(Replan, AdvanceInsideAnEdgeJoinsTheRootToTheEdgesEnd) {
  const auto problem = makeProblem(rocks());
  const auto o = options(3000);
  planning::AoRrtPlanner planner(problem, o);
  const auto before = planner.plan();
  ASSERT_TRUE(before.has_solution);
  ASSERT_GE(before.substeps[0], 3);
  const int s = 2;  // two substeps into the first edge: the dense row of that instant
  const planning::State x = before.dense.row(s).tail<5>().transpose();
  const auto report = planner.advance(x, s * problem.model.params().dt);
  EXPECT_TRUE(report.reconnected);
  const auto after = planner.result();
  ASSERT_TRUE(after.has_solution);
  EXPECT_EQ(after.states.row(0), x.transpose());
  EXPECT_EQ(after.states.row(1), before.states.row(1));  // the edge's own end
  EXPECT_EQ(after.substeps[0], before.substeps[0] - s);
  EXPECT_EQ(after.states.bottomRows(1), before.states.bottomRows(1));
  auto moved = problem;
  moved.start = x;
  expectHonestTree(planner, moved, o);
}

TEST(Replan, AdvanceOffThePathStartsThereAndReplaysTheRest) {
  const auto problem = makeProblem(rocks());
  const auto o = options(3000);
  planning::AoRrtPlanner planner(problem, o);
  const auto before = planner.plan();
  ASSERT_TRUE(before.has_solution);
  planning::State x = before.states.row(1).transpose();
  x[1] += 0.02;  // the rover is 2 cm off the plan's knot
  const auto report = planner.advance(x, before.durations[0]);
  EXPECT_FALSE(report.reconnected);
  EXPECT_EQ(report.kept, 1);
  EXPECT_GT(report.seeded, 0);
  auto moved = problem;
  moved.start = x;
  expectHonestTree(planner, moved, o);
  EXPECT_EQ(planner.result().states.row(0), x.transpose());
  EXPECT_THROW(planner.advance(planning::State::Constant(-1.0), 0.0), std::invalid_argument);  // off the workspace
  EXPECT_THROW(planner.advance(x, -1.0), std::invalid_argument);
}

TEST(Replan, NewObstaclesLeaveOnlyValidEdgesWithHonestCosts) {
  const auto problem = makeProblem(rocks());
  const auto o = options(4000);
  planning::AoRrtPlanner planner(problem, o);
  const auto before = planner.plan();
  ASSERT_TRUE(before.has_solution);
  // a rock across the middle of the plan, and the small rock taken away
  const Eigen::Vector2d mid = before.dense.row(before.dense.rows() / 2).segment<2>(1).transpose();
  std::vector<risk::Obstacle> changed = {rocks()[0], {Circle(mid + Eigen::Vector2d(0.0, 0.3), 0.12), 0.05}};
  const risk::ObstacleField field(changed, 0.2);
  const auto report = planner.updateObstacles(field);
  EXPECT_GT(report.dropped, 0);
  EXPECT_GT(report.recosted, 0);
  EXPECT_EQ(report.kept + report.dropped, before.stats.nodes);
  auto updated = problem;
  updated.field = std::make_shared<const risk::ObstacleField>(field);
  updated.checker = std::make_shared<const collision::FootprintChecker>(field, problem.workspace);
  expectHonestTree(planner, updated, o);
  EXPECT_EQ(planner.problem().field->obstacles().size(), 2u);
  // the same map again changes nothing
  const auto again = planner.updateObstacles(field);
  EXPECT_EQ(again.dropped, 0);
  EXPECT_EQ(again.rechecked, 0);
  planning::AoRrtOptions more = o;
  more.max_iterations = 1000;
  planner.setOptions(more);
  const auto grown = planner.grow();
  EXPECT_TRUE(grown.has_solution);
  expectHonestTree(planner, updated, o);
  EXPECT_THROW(planner.updateObstacles(risk::ObstacleField(changed, 0.3)), std::invalid_argument);  // another rover
}

std::shared_ptr<const planning::UnknownSpace> box(double x0, double y0, double x1, double y1) {
  return std::make_shared<const planning::UnknownSpace>(
      std::vector<geometry::Shape>{geometry::ConvexPolygon({{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}})}, 0.2);
}

TEST(UnknownSpace, IsPricedPerMetreNeverAnObstacleAndStaysExactThroughUpdates) {
  // a band of unseen space across the whole workspace: every route crosses it, so it must not be an obstacle
  auto problem = makeProblem(rocks());
  problem.unknown = box(2.4, 0.0, 2.9, 4.0);
  EXPECT_TRUE(problem.unknown->overlaps({2.25, 1.0}));   // the rover disc (0.2 m) reaches into it
  EXPECT_FALSE(problem.unknown->overlaps({2.15, 1.0}));
  auto o = options(2000);
  o.unknown_cost_per_m = 2.0;
  planning::AoRrtPlanner planner(problem, o);
  const auto plan = planner.plan();
  ASSERT_TRUE(plan.has_solution);
  const auto score = planning::scorePath(problem, o, plan.controls, plan.substeps);
  EXPECT_GE(score.unknown_m, 0.5 + 2 * 0.2 - 0.05);  // the band's width and the disc on both sides, at least
  EXPECT_NEAR(score.cost, plan.cost, 1e-9 * std::max(1.0, plan.cost));  // the price is in the path's cost
  expectHonestTree(planner, problem, o);
  // the band is seen: half of it goes; every edge near the change repriced, the costs exact again
  const auto report = planner.updateMap(*problem.field, box(2.4, 0.0, 2.9, 2.0));
  EXPECT_GT(report.repriced, 0);
  EXPECT_EQ(report.dropped, 0);  // unknown space is never a reason to drop an edge
  auto seen = problem;
  seen.unknown = box(2.4, 0.0, 2.9, 2.0);
  expectHonestTree(planner, seen, o);
  const auto same = planner.updateMap(*problem.field, box(2.4, 0.0, 2.9, 2.0));
  EXPECT_EQ(same.repriced, 0);
  EXPECT_THROW(planner.updateMap(*problem.field, nullptr), std::invalid_argument);
}

TEST(UnknownSpace, APriceSteersTheRouteOutOfIt) {
  auto problem = makeProblem({});
  problem.unknown = box(1.6, 1.0, 4.4, 3.0);  // the straight line's middle, with free space round it
  auto o = options(2500);
  o.unknown_cost_per_m = 0.0;
  const auto free = planning::AoRrtPlanner(problem, o).plan();
  o.unknown_cost_per_m = 5.0;
  const auto priced = planning::AoRrtPlanner(problem, o).plan();
  ASSERT_TRUE(free.has_solution);
  ASSERT_TRUE(priced.has_solution);
  const auto in = [&](const planning::AoRrtResult& r) { return problem.unknown->lengthInside(r.dense.rightCols<5>()); };
  EXPECT_GT(in(free), 1.0);
  EXPECT_LT(in(priced), 0.5 * in(free));
}

TEST(Guide, AGridRouteThreadsANarrowPassageAndKeepsThePlanAFunctionOfItsSeed) {
  // a wall 1.4 m thick across the workspace with one 0.8 m slit, off the straight line
  auto wall = [](double y0, double y1) {
    return risk::Obstacle{geometry::ConvexPolygon({{2.3, y0}, {3.7, y0}, {3.7, y1}, {2.3, y1}}), 0.02};
  };
  const auto problem = makeProblem({wall(0.0, 2.6), wall(3.4, 4.0)});
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> guide(9, 2);
  guide << 0.5, 2.0, 1.2, 2.5, 1.9, 3.0, 2.3, 3.0, 3.0, 3.0, 3.7, 3.0, 4.2, 2.6, 4.9, 2.2, 5.5, 2.0;
  int guided = 0, plain = 0;
  // measured on x86-64 at this commit: guided 8 of 10, plain 5 (16 seeds: 11 and 6). The count depends on the
  // random streams, which FMA contraction changes on other targets, so the test asks for no loss, and a gain
  const int seeds = 10;
  for (std::uint64_t seed = 1; seed <= static_cast<std::uint64_t>(seeds); ++seed) {
    const auto o = options(700, 1, seed);
    planning::AoRrtPlanner a(problem, o);
    plain += a.plan().has_solution;
    planning::AoRrtPlanner b(problem, o);
    b.setGuide(guide);
    EXPECT_EQ(b.guideSize(), 9u);
    const auto r = b.plan();
    guided += r.has_solution;
    if (seed == 1) {
      planning::AoRrtPlanner c(problem, o);
      c.setGuide(guide);
      const auto again = c.plan();  // the same seed, batch and guide: the same plan
      EXPECT_EQ(again.has_solution, r.has_solution);
      if (r.has_solution) EXPECT_EQ(again.cost, r.cost);
    }
  }
  EXPECT_GE(guided, plain + 1) << "guided " << guided << " of " << seeds << ", plain " << plain;
  planning::AoRrtPlanner d(problem, options(10));
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> bad(1, 2);
  bad << std::nan(""), 1.0;
  EXPECT_THROW(d.setGuide(bad), std::invalid_argument);
}

TEST(Replan, SeedReplaysAPathUpToItsFirstInvalidEdge) {
  const auto problem = makeProblem(rocks());
  const auto o = options(3000);
  planning::AoRrtPlanner source(problem, o);
  const auto path = source.plan();
  ASSERT_TRUE(path.has_solution);
  planning::AoRrtPlanner planner(problem, options(1));
  const auto report = planner.seed(path.controls, path.substeps);
  EXPECT_EQ(report.seeded, path.controls.rows());
  ASSERT_TRUE(report.has_solution);  // the replayed path reaches the goal again: a solution
  EXPECT_NEAR(report.cost, path.cost, 1e-9 * path.cost);
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> bad = path.controls;
  EXPECT_THROW(planner.seed(bad, path.substeps.head(1)), std::invalid_argument);
}

/// The service's test problem: two rocks between start and goal, a 3 x 3 set M.
struct ServiceProblem {
  io::ScenarioData scenario;
  io::ConformalData conformal;
  ServiceProblem() {
    scenario.name = "test";
    scenario.workspace = {6.0, 4.0};
    scenario.robot_radius = 0.2;
    scenario.start << 0.5, 2.0, 0.0, 0.0, 0.0;
    scenario.goal << 5.5, 2.0, 0.0, 0.0, 0.0;
    scenario.goal_tolerance_position = 0.3;
    scenario.obstacles = rocks();
    conformal.confidence = 0.95;
    conformal.linear = {-0.13, 0.13};
    conformal.angular = {-0.5, 0.5};
    conformal.n_linear = conformal.n_angular = 3;
    conformal.grid = grid3x3(0.13, 0.5);
  }
};

TEST(PlanService, AnswersEveryRequestOnOneLineAndKeepsItsTree) {
  const ServiceProblem p;
  service::PlanService service(p.scenario, dynamics::RoverModel(dynamics::loadModelFile(modelPath())), p.conformal,
                               options(0));
  const auto ask = [&](const std::string& line) { return nlohmann::json::parse(service.handle(line)); };
  const auto planned = ask(R"({"op": "plan", "iterations": 1500})");
  ASSERT_TRUE(planned["ok"].get<bool>()) << planned.dump();
  EXPECT_EQ(planned["format"], "riskplan.trajectory/1");
  EXPECT_TRUE(planned["timings"].contains("request_s") && planned["timings"].contains("plan_s"));
  const auto nodes = planned["stats"]["nodes"].get<long>();
  const auto more = ask(R"({"op": "plan", "iterations": 500})");
  EXPECT_GT(more["stats"]["nodes"].get<long>(), nodes);  // the same tree grew on
  for (const char* bad : {"{", "[1, 2]", R"({"op": 3})", R"({"op": "fly"})", R"({"op": "plan", "iterations": -1})",
                          R"({"op": "advance", "state": [1, 2], "time": 0})", R"({"op": "plan", "speed": 1})",
                          R"({"op": "update", "scenario": {"obstacles": []}})"}) {
    const auto answer = ask(bad);
    EXPECT_TRUE(answer.contains("error")) << bad;
    EXPECT_TRUE(answer.contains("timings")) << bad;
  }
  const auto stats = ask(R"({"op": "stats"})");
  EXPECT_EQ(stats["errors"].get<long>(), 8);
  EXPECT_FALSE(service.done());
  EXPECT_TRUE(ask(R"({"op": "quit"})")["ok"].get<bool>());
  EXPECT_TRUE(service.done());
}

TEST(PlanService, JudgesEveryPlanByTheRiskBudgetAndStaysUp) {
  const ServiceProblem p;
  // a budget no plan between the rocks can meet: the answer says so, as riskplan_plan's one-shot does
  service::PlanService service(p.scenario, dynamics::RoverModel(dynamics::loadModelFile(modelPath())), p.conformal,
                               options(0), 1e-9);
  const auto ask = [&](const std::string& line) { return nlohmann::json::parse(service.handle(line)); };
  const auto strict = ask(R"({"op": "plan", "iterations": 1500})");
  ASSERT_TRUE(strict["ok"].get<bool>()) << strict.dump();
  ASSERT_GT(strict["metrics"]["collision_probability"].get<double>(), 1e-9);
  EXPECT_EQ(strict["status"], "over_risk_budget");
  EXPECT_EQ(strict["nav2_error_code"].get<int>(), 208);
  EXPECT_EQ(strict["nav2_error"], "NO_VALID_PATH");
  EXPECT_DOUBLE_EQ(strict["risk_budget"].get<double>(), 1e-9);
  // the service goes on: the same tree, judged under a request's own budget, is solved
  const auto relaxed = ask(R"({"op": "plan", "iterations": 200, "risk_budget": 1.0})");
  ASSERT_TRUE(relaxed["ok"].get<bool>()) << relaxed.dump();
  EXPECT_EQ(relaxed["status"], "solved");
  EXPECT_EQ(relaxed["nav2_error_code"].get<int>(), 0);
  EXPECT_EQ(relaxed["nav2_error"], "NONE");
  for (const char* bad : {R"({"op": "plan", "risk_budget": 0})", R"({"op": "plan", "risk_budget": 1.5})",
                          R"({"op": "plan", "risk_budget": "low"})"}) {
    const auto answer = ask(bad);
    ASSERT_TRUE(answer.contains("error")) << bad;
    EXPECT_NE(answer["error"].get<std::string>().find("risk_budget"), std::string::npos) << answer.dump();
  }
  EXPECT_FALSE(service.done());
  EXPECT_THROW(service::PlanService(p.scenario, dynamics::RoverModel(dynamics::loadModelFile(modelPath())),
                                    p.conformal, options(0), 2.0),
               std::invalid_argument);
}

TEST(RiskBudget, OneVerdictForEveryEntryPoint) {
  using planning::budgetVerdict;
  const auto within = budgetVerdict("solved", true, 0.01, 0.01);  // at the budget is within it
  EXPECT_TRUE(within.within);
  EXPECT_FALSE(within.over);
  EXPECT_EQ(within.status, "solved");
  EXPECT_EQ(within.nav2, planning::Nav2Code::kNone);
  const auto over = budgetVerdict("refined_scp", true, 0.0100001, 0.01);
  EXPECT_TRUE(over.over);
  EXPECT_EQ(over.status, "over_risk_budget");
  EXPECT_EQ(over.nav2, planning::Nav2Code::kNoValidPath);
  const auto nan = budgetVerdict("solved", true, std::nan(""), 0.5);  // an unknown prediction is never within
  EXPECT_TRUE(nan.over);
  const auto none = budgetVerdict("no_solution", false, 0.0, 0.01);
  EXPECT_FALSE(none.within || none.over);
  EXPECT_EQ(none.status, "no_solution");
  EXPECT_EQ(none.nav2, planning::Nav2Code::kNoValidPath);
  EXPECT_EQ(budgetVerdict("no_solution", false, 0.0, 0.01, true).nav2, planning::Nav2Code::kTimeout);
  for (double bad : {0.0, -0.1, 1.0000001, std::nan(""), static_cast<double>(INFINITY)})
    EXPECT_THROW(planning::checkedRiskBudget(bad, "--risk-budget"), std::invalid_argument) << bad;
  try {
    planning::checkedRiskBudget(2.0, "--risk-budget");
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--risk-budget: expected a probability in (0, 1]"), std::string::npos);
  }
  EXPECT_DOUBLE_EQ(planning::checkedRiskBudget(1.0), 1.0);
}
