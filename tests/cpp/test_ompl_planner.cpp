// AoRrtOmplPlanner as a real OMPL planner: start and goal from the
// ProblemDefinition, declared parameters with ranges, solve() resumes the same
// anytime search, clear() starts it again, unknown goal types are refused.
#include <gtest/gtest.h>

#include <ompl/base/goals/GoalState.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/control/PathControl.h>

#include <string>

#include "riskplan/ompl_bridge/aorrt_ompl_planner.hpp"
#include "riskplan/ompl_bridge/ompl_problem.hpp"

using namespace riskplan;
namespace ob = ompl::base;

namespace {

planning::PlanningProblem makeProblem() {
  const auto file = dynamics::loadModelFile(std::string(RISKPLAN_SOURCE_DIR) + "/python/riskplan/models/default_model.json");
  planning::State start, goal;
  start << 0.5, 2.0, 0.0, 0.0, 0.0;
  goal << 5.5, 2.0, 0.0, 0.0, 0.0;
  planning::Disturbances W(2, 9);
  for (int i = 0; i < 9; ++i) W.col(i) << 0.13 * (i / 3 - 1), 0.5 * (i % 3 - 1);
  return planning::PlanningProblem(dynamics::RoverModel(file),
                                   risk::ObstacleField({{geometry::Circle({3.0, 2.0}, 0.5), 0.1}}, 0.2), {6.0, 4.0},
                                   start, goal, 0.3, 0.0, W);
}

/// A termination condition that never fires: each solve() ends on its iteration budget, deterministically.
ob::PlannerTerminationCondition never() { return ob::PlannerTerminationCondition([] { return false; }); }

}  // namespace

TEST(AoRrtOmplPlanner, DeclaresItsParametersWithRanges) {
  const auto problem = makeProblem();
  planning::AoRrtOptions o;
  const auto op = ompl_bridge::makeOmplProblem(problem, o);
  ompl_bridge::AoRrtOmplPlanner planner(op.si, problem, o);
  for (const char* name : {"risk_weight", "alpha", "goal_bias", "extension_candidates", "min_substeps", "max_substeps",
                           "cost_weight", "time_weight"}) {
    ASSERT_TRUE(planner.params().hasParam(name)) << name;
    EXPECT_FALSE(planner.params()[name].getRangeSuggestion().empty()) << name;
  }
  EXPECT_TRUE(planner.params().setParam("risk_weight", "12.5"));
  EXPECT_DOUBLE_EQ(planner.options().risk_weight, 12.5);
  EXPECT_NEAR(std::stod(planner.params()["alpha"].getValue()), o.alpha, 1e-12);  // the options' value, as text
  EXPECT_FALSE(planner.params().setParam("alpha", "2.0"));  // validated: out of (0, 1)
  EXPECT_NEAR(planner.options().alpha, o.alpha, 1e-15);
}

TEST(AoRrtOmplPlanner, SolveResumesTheSearchAndClearRestartsIt) {
  const auto problem = makeProblem();
  planning::AoRrtOptions o;
  o.max_iterations = 700;  // per solve() call
  const auto op = ompl_bridge::makeOmplProblem(problem, o);
  auto planner = std::make_shared<ompl_bridge::AoRrtOmplPlanner>(op.si, problem, o);
  planner->setProblemDefinition(op.pdef);
  planner->setup();
  ASSERT_EQ(planner->solve(never()), ob::PlannerStatus::EXACT_SOLUTION);
  EXPECT_EQ(planner->iterations(), 700);
  const double first = planner->bestCost();
  ASSERT_TRUE(op.pdef->hasExactSolution());
  planner->solve(never());
  EXPECT_EQ(planner->iterations(), 1400);  // the same tree grew on
  EXPECT_LE(planner->bestCost(), first);
  // the same budget in one call gives the same search
  planning::AoRrtOptions o2 = o;
  o2.max_iterations = 1400;
  const auto op2 = ompl_bridge::makeOmplProblem(problem, o2);
  auto once = std::make_shared<ompl_bridge::AoRrtOmplPlanner>(op2.si, problem, o2);
  once->setProblemDefinition(op2.pdef);
  once->setup();
  once->solve(never());
  EXPECT_EQ(once->bestCost(), planner->bestCost());
  planner->clear();
  EXPECT_EQ(planner->iterations(), 0);
  planner->solve(never());
  EXPECT_EQ(planner->iterations(), 700);
  EXPECT_EQ(planner->bestCost(), first);  // from the seed again
}

TEST(AoRrtOmplPlanner, ReadsStartAndGoalStateFromTheProblemDefinition) {
  const auto problem = makeProblem();
  planning::AoRrtOptions o;
  o.max_iterations = 3000;
  const auto op = ompl_bridge::makeOmplProblem(problem, o);
  auto pdef = std::make_shared<ob::ProblemDefinition>(op.si);
  ob::ScopedState<> start(op.si->getStateSpace()), goal(op.si->getStateSpace());
  auto set = [](ob::ScopedState<>& s, double x, double y) {
    auto* c = s->as<ob::CompoundState>();
    c->as<ob::SE2StateSpace::StateType>(0)->setXY(x, y);
    c->as<ob::SE2StateSpace::StateType>(0)->setYaw(0.0);
    c->as<ob::RealVectorStateSpace::StateType>(1)->values[0] = 0.0;
    c->as<ob::RealVectorStateSpace::StateType>(1)->values[1] = 0.0;
    c->as<ob::RealVectorStateSpace::StateType>(2)->values[0] = 0.0;
  };
  set(start, 5.5, 3.5);  // not the scenario's start: from the problem definition
  set(goal, 1.0, 0.6);
  pdef->addStartState(start);
  auto g = std::make_shared<ob::GoalState>(op.si);
  g->setState(goal);
  g->setThreshold(0.3);
  pdef->setGoal(g);
  pdef->setOptimizationObjective(op.pdef->getOptimizationObjective());
  auto planner = std::make_shared<ompl_bridge::AoRrtOmplPlanner>(op.si, problem, o);
  planner->setProblemDefinition(pdef);
  planner->setup();
  ASSERT_EQ(planner->solve(never()), ob::PlannerStatus::EXACT_SOLUTION);
  auto* path = pdef->getSolutionPath()->as<ompl::control::PathControl>();
  const auto* first = path->getState(0)->as<ob::CompoundState>();
  EXPECT_NEAR(first->as<ob::SE2StateSpace::StateType>(0)->getX(), 5.5, 1e-12);
  const auto* last = path->getStates().back()->as<ob::CompoundState>();
  const auto* se2 = last->as<ob::SE2StateSpace::StateType>(0);
  EXPECT_LE(std::hypot(se2->getX() - 1.0, se2->getY() - 0.6), 0.3 + 1e-9);
}

TEST(AoRrtOmplPlanner, RefusesAGoalTypeItCannotReadAsAGoalRegion) {
  // ob::GoalStates is an OMPL goal region of several states: neither riskplan's region nor one GoalState
  const auto problem = makeProblem();
  planning::AoRrtOptions o;
  o.max_iterations = 100;
  const auto op = ompl_bridge::makeOmplProblem(problem, o);
  auto pdef = std::make_shared<ob::ProblemDefinition>(op.si);
  pdef->addStartState(op.pdef->getStartState(0));
  auto goals = std::make_shared<ob::GoalStates>(op.si);
  ob::ScopedState<> g(op.si->getStateSpace());
  g = op.pdef->getStartState(0);
  goals->addState(g);
  pdef->setGoal(goals);
  pdef->setOptimizationObjective(op.pdef->getOptimizationObjective());
  auto planner = std::make_shared<ompl_bridge::AoRrtOmplPlanner>(op.si, problem, o);
  planner->setProblemDefinition(pdef);
  planner->setup();
  EXPECT_EQ(planner->solve(never()), ob::PlannerStatus::UNRECOGNIZED_GOAL_TYPE);
  EXPECT_EQ(planner->iterations(), 0);
  EXPECT_FALSE(pdef->hasSolution());
}
