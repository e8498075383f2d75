#include "riskplan/ompl_bridge/ompl_problem.hpp"

#include "riskplan/ompl_bridge/aorrt_ompl_planner.hpp"
#include "riskplan/ompl_bridge/ompl_state.hpp"

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/objectives/StateCostIntegralObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/config.h>
#include <ompl/control/PathControl.h>
#include <ompl/control/SpaceInformation.h>
#include <ompl/control/planners/rrt/RRT.h>
#include <ompl/control/planners/sst/SST.h>
#include <ompl/control/spaces/RealVectorControlSpace.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace riskplan::ompl_bridge {
namespace ob = ompl::base;
namespace oc = ompl::control;
using planning::PlanningProblem;
using planning::State;

namespace {

class Propagator : public oc::StatePropagator {
 public:
  Propagator(const oc::SpaceInformationPtr& si, const PlanningProblem& p, const planning::AoRrtOptions& o)
      : oc::StatePropagator(si), p_(p), o_(o), control_(o.control), kappa_(risk::cvarKappa(o.alpha)) {}
  void propagate(const ob::State* start, const oc::Control* control, double duration, ob::State* result) const override {
    const double* u = control->as<oc::RealVectorControlSpace::ControlType>()->values;
    const dynamics::Control uc(u[0], u[1]);
    const double dt = p_.model.params().dt;
    const int steps = std::max(1, static_cast<int>(std::lround(duration / dt)));
    State x = toState(start);
    double cost = costOf(start);
    for (int i = 0; i < steps; ++i) {
      x = p_.model.step(x, uc, dynamics::Disturbance::Zero());
      const double viol = std::max(0.0, -p_.field->riskSdfWithKappa(x.head<2>(), kappa_));
      cost += (planning::effortRate(control_, uc) + o_.time_weight + o_.risk_weight * viol) * dt;
    }
    fromState(x, cost, result);
  }

 private:
  const PlanningProblem& p_;
  planning::AoRrtOptions o_;  // a copy: the space information may outlive the caller's options
  planning::ControlOptions control_;
  double kappa_;
};

/// motionCost(s1, s2) = c(s2) - c(s1): the cost coordinate the propagator accumulates.
class AccumulatedCost : public ob::OptimizationObjective {
 public:
  explicit AccumulatedCost(const ob::SpaceInformationPtr& si) : ob::OptimizationObjective(si) {
    description_ = "riskplan accumulated edge cost";
  }
  ob::Cost stateCost(const ob::State*) const override { return identityCost(); }
  ob::Cost motionCost(const ob::State* s1, const ob::State* s2) const override {
    return ob::Cost(costOf(s2) - costOf(s1));
  }
};

bool g_seeded = false;

}  // namespace

// OMPL 1.5's OMPL_VERSION macro is empty; build the string from the numbers.
std::string omplVersion() {
  return std::to_string(OMPL_MAJOR_VERSION) + "." + std::to_string(OMPL_MINOR_VERSION) + "." +
         std::to_string(OMPL_PATCH_VERSION);
}

OmplProblem makeOmplProblem(const PlanningProblem& problem, const planning::AoRrtOptions& options) {
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
  const auto& params = problem.model.params();
  auto se2 = std::make_shared<ob::SE2StateSpace>();
  ob::RealVectorBounds b2(2);
  b2.setLow(0, problem.checker->robotRadius());
  b2.setHigh(0, problem.workspace.x() - problem.checker->robotRadius());
  b2.setLow(1, problem.checker->robotRadius());
  b2.setHigh(1, problem.workspace.y() - problem.checker->robotRadius());
  se2->setBounds(b2);
  auto vel = std::make_shared<ob::RealVectorStateSpace>(2);
  ob::RealVectorBounds bv(2);
  bv.setLow(0, params.v_cmd_min - 0.2);
  bv.setHigh(0, params.v_cmd_max + 0.2);
  bv.setLow(1, params.omega_cmd_min - 0.5);
  bv.setHigh(1, params.omega_cmd_max + 0.5);
  vel->setBounds(bv);
  auto cost = std::make_shared<ob::RealVectorStateSpace>(1);
  cost->setBounds(0.0, 1e9);
  auto space = std::make_shared<ob::CompoundStateSpace>();
  space->addSubspace(se2, 1.0);
  space->addSubspace(vel, options.velocity_weight);
  space->addSubspace(cost, 0.0);
  space->lock();

  auto cspace = std::make_shared<oc::RealVectorControlSpace>(space, 2);
  ob::RealVectorBounds bc(2);
  bc.setLow(0, params.v_cmd_min);
  bc.setHigh(0, params.v_cmd_max);
  bc.setLow(1, params.omega_cmd_min);
  bc.setHigh(1, params.omega_cmd_max);
  cspace->setBounds(bc);

  auto si = std::make_shared<oc::SpaceInformation>(space, cspace);
  si->setStatePropagator(std::make_shared<Propagator>(si, problem, options));
  const double margin = problem.holdableMargin(options.clearance_margin);  // AO-RRT's hard check, the same rule
  si->setStateValidityChecker([&problem, margin](const ob::State* s) {
    const State x = toState(s);
    return problem.isValid(x.head<2>(), margin);
  });
  si->setPropagationStepSize(params.dt);
  si->setMinMaxControlDuration(options.min_substeps, options.max_substeps);
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> start(space);
  fromState(problem.start, 0.0, start.get());
  pdef->addStartState(start);
  pdef->setGoal(std::make_shared<GoalRegion>(si, problem));
  pdef->setOptimizationObjective(std::make_shared<AccumulatedCost>(si));

  return OmplProblem{si, pdef};
}

namespace {

/// SST, RRT or AO-RRT on `si`; `aorrt` is set for AO-RRT (its own iteration count and budget).
ob::PlannerPtr makePlanner(const std::string& name, const oc::SpaceInformationPtr& si, const PlanningProblem& problem,
                           const planning::AoRrtOptions& options, std::size_t max_iterations,
                           std::shared_ptr<AoRrtOmplPlanner>* aorrt) {
  if (name == "sst") {
    auto sst = std::make_shared<oc::SST>(si);
    sst->setGoalBias(options.goal_bias);
    sst->setSelectionRadius(0.4);
    sst->setPruningRadius(0.1);
    return sst;
  }
  if (name == "rrt") {
    auto rrt = std::make_shared<oc::RRT>(si);
    rrt->setGoalBias(options.goal_bias);
    return rrt;
  }
  if (name == "aorrt") {
    planning::AoRrtOptions o = options;
    if (max_iterations > 0) o.max_iterations = max_iterations;
    *aorrt = std::make_shared<AoRrtOmplPlanner>(si, problem, o);
    return *aorrt;
  }
  throw std::invalid_argument("runOmplPlanner: unknown planner '" + name + "' (expected aorrt, sst or rrt)");
}

/// The solution path's controls and substep counts (of dt) into `run`.
void readSolution(const ob::ProblemDefinitionPtr& pdef, double dt, OmplRun& run) {
  auto* path = pdef->getSolutionPath()->as<oc::PathControl>();
  const std::size_t K = path->getControlCount();
  run.controls.resize(K, 2);
  run.substeps.resize(K);
  for (std::size_t k = 0; k < K; ++k) {
    const double* u = path->getControl(k)->as<oc::RealVectorControlSpace::ControlType>()->values;
    run.controls.row(k) << u[0], u[1];
    run.substeps[k] = static_cast<int>(std::lround(path->getControlDuration(k) / dt));
  }
}

}  // namespace

OmplRun runOmplPlanner(const PlanningProblem& problem, const planning::AoRrtOptions& options, const std::string& name,
                       double time_limit, std::uint64_t seed, std::size_t max_iterations) {
  if (!(time_limit > 0.0)) throw std::invalid_argument("runOmplPlanner: time_limit must be > 0");
  if (!g_seeded) {
    ompl::RNG::setSeed(static_cast<std::uint_fast32_t>(seed));
    g_seeded = true;
  }
  const OmplProblem op = makeOmplProblem(problem, options);
  const auto& pdef = op.pdef;
  std::shared_ptr<AoRrtOmplPlanner> aorrt;
  const ob::PlannerPtr planner = makePlanner(name, op.si, problem, options, max_iterations, &aorrt);
  planner->setProblemDefinition(pdef);
  planner->setup();
  const auto t0 = std::chrono::steady_clock::now();
  std::size_t checks = 0;
  const auto deadline = t0 + std::chrono::duration<double>(time_limit);
  const bool count_checks = !aorrt;
  planner->solve(ob::PlannerTerminationCondition([&] {
    if (count_checks && ++checks > max_iterations && max_iterations > 0) return true;
    return std::chrono::steady_clock::now() >= deadline;
  }));
  OmplRun run;
  run.planner = name;
  run.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  run.solved = pdef->hasExactSolution();
  if (aorrt)
    run.iterations = static_cast<std::size_t>(aorrt->iterations());
  else
    run.iterations = max_iterations > 0 ? std::min(checks, max_iterations) : checks;
  if (run.solved) readSolution(pdef, problem.model.params().dt, run);
  return run;
}

}  // namespace riskplan::ompl_bridge
