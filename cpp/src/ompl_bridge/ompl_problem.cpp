#include "riskplan/ompl_bridge/ompl_problem.hpp"

#include <ompl/base/goals/GoalState.h>
#include <limits>

#include "riskplan/ompl_bridge/aorrt_ompl_planner.hpp"

#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/goals/GoalRegion.h>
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

State toState(const ob::State* s) {
  const auto* c = s->as<ob::CompoundState>();
  const auto* se2 = c->as<ob::SE2StateSpace::StateType>(0);
  const auto* vel = c->as<ob::RealVectorStateSpace::StateType>(1);
  State x;
  x << se2->getX(), se2->getY(), se2->getYaw(), vel->values[0], vel->values[1];
  return x;
}

double& costOf(ob::State* s) { return s->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(2)->values[0]; }
double costOf(const ob::State* s) {
  return s->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(2)->values[0];
}

void fromState(const State& x, double cost, ob::State* s) {
  auto* c = s->as<ob::CompoundState>();
  auto* se2 = c->as<ob::SE2StateSpace::StateType>(0);
  se2->setXY(x[0], x[1]);
  se2->setYaw(planning::wrapAngle(x[2]));
  auto* vel = c->as<ob::RealVectorStateSpace::StateType>(1);
  vel->values[0] = x[3];
  vel->values[1] = x[4];
  costOf(s) = cost;
}

class Propagator : public oc::StatePropagator {
 public:
  Propagator(const oc::SpaceInformationPtr& si, const PlanningProblem& p, const planning::AoRrtOptions& o)
      : oc::StatePropagator(si), p_(p), o_(o), control_(o.control()), kappa_(risk::cvarKappa(o.alpha)) {}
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

class Goal : public ob::GoalRegion {
 public:
  Goal(const ob::SpaceInformationPtr& si, const PlanningProblem& p) : ob::GoalRegion(si), p_(p) { setThreshold(1e-9); }
  double distanceGoal(const ob::State* s) const override {
    const State x = toState(s);
    double d = std::max(0.0, p_.goalDistance(x) - p_.goal_tolerance_position);
    if (p_.goal_tolerance_heading > 0.0)
      d += std::max(0.0, std::abs(planning::wrapAngle(x[2] - p_.goal[2])) - p_.goal_tolerance_heading);
    return d;
  }

 private:
  const PlanningProblem& p_;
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

// ---- AoRrtOmplPlanner ------------------------------------------------------------------------------------------

AoRrtOmplPlanner::AoRrtOmplPlanner(const oc::SpaceInformationPtr& si, const PlanningProblem& problem,
                                   const planning::AoRrtOptions& options)
    : ob::Planner(si, "RiskAwareAORRT"),
      csi_(si),
      base_(problem),
      options_(options),
      best_cost_(std::numeric_limits<double>::infinity()) {
  options_.validate();
  specs_.approximateSolutions = false;
  specs_.optimizingPaths = true;
  specs_.recognizedGoal = ob::GOAL_REGION;
  using O = planning::AoRrtOptions;
  declareOption<double>("risk_weight", &O::risk_weight, "0.:1.:1000.");
  declareOption<double>("alpha", &O::alpha, "0.001:0.001:0.5");
  declareOption<double>("goal_bias", &O::goal_bias, "0.:.05:1.");
  declareOption<int>("extension_candidates", &O::extension_candidates, "1:1:32");
  declareOption<int>("min_substeps", &O::min_substeps, "1:1:100");
  declareOption<int>("max_substeps", &O::max_substeps, "1:1:200");
  declareOption<double>("cost_weight", &O::cost_weight, "0.:.1:10.");
  declareOption<double>("time_weight", &O::time_weight, "0.:.1:10.");
  addPlannerProgressProperty("best cost REAL", [this] { return std::to_string(best_cost_); });
  addPlannerProgressProperty("iterations INTEGER", [this] { return std::to_string(iterations_); });
}

AoRrtOmplPlanner::~AoRrtOmplPlanner() = default;

template <class T>
void AoRrtOmplPlanner::declareOption(const std::string& name, T planning::AoRrtOptions::*field,
                                     const std::string& range) {
  params_.declareParam<T>(
      name,
      [this, field](T value) {
        planning::AoRrtOptions o = options_;
        o.*field = value;
        setOptions(o);  // validated: an out-of-domain value throws std::invalid_argument
      },
      [this, field] { return options_.*field; });
  params_[name].setRangeSuggestion(range);
}

void AoRrtOmplPlanner::setOptions(const planning::AoRrtOptions& options) {
  options.validate();
  options_ = options;
  if (planner_) {
    planning::AoRrtOptions o = options_;
    o.time_limit = planning::kMaxTimeLimit;  // the termination condition decides
    planner_->setOptions(o);
  }
}

void AoRrtOmplPlanner::clear() {
  ob::Planner::clear();
  planner_.reset();
  problem_.reset();
  iterations_ = 0;
  best_cost_ = std::numeric_limits<double>::infinity();
}

void AoRrtOmplPlanner::setProblemDefinition(const ob::ProblemDefinitionPtr& pdef) {
  ob::Planner::setProblemDefinition(pdef);
  planner_.reset();  // a new problem: a new tree
  problem_.reset();
  iterations_ = 0;
  best_cost_ = std::numeric_limits<double>::infinity();
}

ob::PlannerStatus AoRrtOmplPlanner::startSearch() {
  if (pdef_->getStartStateCount() == 0) return ob::PlannerStatus::INVALID_START;
  const ob::State* s0 = pdef_->getStartState(0);
  if (!si_->isValid(s0)) return ob::PlannerStatus::INVALID_START;
  auto problem = std::make_unique<PlanningProblem>(base_);
  problem->start = toState(s0);
  const ob::GoalPtr& goal = pdef_->getGoal();
  if (!goal) return ob::PlannerStatus::INVALID_GOAL;
  if (dynamic_cast<const Goal*>(goal.get()) == nullptr) {
    const auto* gs = dynamic_cast<const ob::GoalState*>(goal.get());
    if (gs == nullptr || gs->getState() == nullptr) return ob::PlannerStatus::UNRECOGNIZED_GOAL_TYPE;
    problem->goal = toState(gs->getState());
    problem->goal_tolerance_position = gs->getThreshold();
    problem->goal_tolerance_heading = 0.0;
  }
  problem_ = std::move(problem);
  planning::AoRrtOptions o = options_;
  o.time_limit = planning::kMaxTimeLimit;  // the termination condition decides
  planner_ = std::make_unique<planning::AoRrtPlanner>(*problem_, o);
  return ob::PlannerStatus::UNKNOWN;
}

ob::PlannerStatus AoRrtOmplPlanner::solve(const ob::PlannerTerminationCondition& ptc) {
  checkValidity();
  if (!planner_) {
    const ob::PlannerStatus status = startSearch();
    if (status != ob::PlannerStatus::UNKNOWN) return status;
  }
  const double before = best_cost_;
  const planning::PlanResult r = planner_->grow([&ptc] { return ptc(); });
  iterations_ = r.stats.iterations;
  if (!r.has_solution) return ob::PlannerStatus::TIMEOUT;
  if (r.cost < before) {
    best_cost_ = r.cost;
    auto path = std::make_shared<oc::PathControl>(csi_);
    double cost = 0.0;
    ob::State* s = csi_->allocState();
    fromState(r.states.row(0).transpose(), cost, s);
    path->getStates().push_back(s);
    for (Eigen::Index k = 0; k < r.controls.rows(); ++k) {
      oc::Control* c = csi_->allocControl();
      auto* cv = c->as<oc::RealVectorControlSpace::ControlType>();
      cv->values[0] = r.controls(k, 0);
      cv->values[1] = r.controls(k, 1);
      cost += r.edge_cost[k];
      ob::State* sk = csi_->allocState();
      fromState(r.states.row(k + 1).transpose(), cost, sk);
      path->getStates().push_back(sk);
      path->getControls().push_back(c);
      path->getControlDurations().push_back(r.durations[k]);
    }
    pdef_->addSolutionPath(path, false, 0.0, getName());
  }
  return ob::PlannerStatus::EXACT_SOLUTION;
}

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
  pdef->setGoal(std::make_shared<Goal>(si, problem));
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
