#include "riskplan/ompl_bridge/aorrt_ompl_planner.hpp"

#include <ompl/base/goals/GoalState.h>
#include <ompl/control/PathControl.h>
#include <ompl/control/spaces/RealVectorControlSpace.h>

#include <limits>

#include "riskplan/ompl_bridge/ompl_state.hpp"

namespace riskplan::ompl_bridge {
namespace ob = ompl::base;
namespace oc = ompl::control;
using planning::PlanningProblem;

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
  if (dynamic_cast<const GoalRegion*>(goal.get()) == nullptr) {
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
  const planning::AoRrtResult r = planner_->grow([&ptc] { return ptc(); });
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

}  // namespace riskplan::ompl_bridge
