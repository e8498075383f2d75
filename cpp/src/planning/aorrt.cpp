#include "riskplan/planning/aorrt.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

namespace riskplan::planning {
namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

using geometry::kPi;

}  // namespace

std::string toString(PlanStatus s) {
  switch (s) {
    case PlanStatus::kSolved: return "solved";
    case PlanStatus::kNoSolution: return "no_solution";
    case PlanStatus::kCancelled: return "cancelled";
  }
  return "unknown";
}

AoRrtPlanner::AoRrtPlanner(const PlanningProblem& problem, AoRrtOptions options)
    : problem_(problem),
      options_(options),
      index_(Eigen::Vector2d::Zero(), problem.workspace, StateDistanceWeights{}) {  // rebuilt by setOptions
  setOptions(options);
}

void AoRrtPlanner::setOptions(const AoRrtOptions& options) {
  options.validate();
  const bool weights_changed = options.heading_weight != options_.heading_weight ||
                               options.velocity_weight != options_.velocity_weight ||
                               options.yaw_rate_weight != options_.yaw_rate_weight;
  options_ = options;
  evaluator_ = std::make_unique<EdgeEvaluator>(problem_, options_.control, options_.alpha,
                                               problem_.holdableMargin(options_.clearance_margin));
  if (!started_ || weights_changed) clear();  // the index is built for one distance
}

void AoRrtPlanner::clear() {
  started_ = false;
  nodes_.clear();
  const auto& params = problem_.model.params();
  index_ = StateCostNearest(Eigen::Vector2d::Zero(), problem_.workspace,
                            StateDistanceWeights{options_.heading_weight, options_.velocity_weight,
                                                 options_.yaw_rate_weight},
                            params.v_cmd_min, params.v_cmd_max);
  stats_ = TreeStats{};
  timings_ = Timings{};
  trace_.clear();
  growth_.clear();
  c_best_ = std::numeric_limits<double>::infinity();
  best_node_ = -1;
}

void AoRrtPlanner::start() {
  clear();
  started_ = true;
  rng_.seed(options_.seed);
  insertNode(Node{problem_.start, 0.0, -1, Control::Zero(), 0, 0.0, 0.0, false});
}

double AoRrtPlanner::heuristic(const State& x) const {
  const auto& p = problem_.model.params();
  const double vmax = options_.speed_bound_factor * std::max(std::abs(p.v_cmd_max), std::abs(p.v_cmd_min));
  return options_.time_weight * std::max(0.0, problem_.goalDistance(x) - problem_.goal_tolerance_position) / vmax;
}

State AoRrtPlanner::sampleState(double* cost_bound) {
  const auto& params = problem_.model.params();
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng_); };
  const double r = problem_.checker->robotRadius();
  const double width = problem_.workspace.x(), height = problem_.workspace.y();
  State xs;
  if (unit(rng_) < options_.goal_bias) {
    const double a = uniform(-kPi, kPi), rad = problem_.goal_tolerance_position * std::sqrt(unit(rng_));
    xs << problem_.goal[0] + rad * std::cos(a), problem_.goal[1] + rad * std::sin(a),
        problem_.goal_tolerance_heading > 0.0
            ? problem_.goal[2] + uniform(-problem_.goal_tolerance_heading, problem_.goal_tolerance_heading)
            : uniform(-kPi, kPi),
        uniform(params.v_cmd_min, params.v_cmd_max), uniform(params.omega_cmd_min, params.omega_cmd_max);
  } else {
    xs << uniform(r, width - r), uniform(r, height - r), uniform(-kPi, kPi),
        uniform(params.v_cmd_min, params.v_cmd_max), uniform(params.omega_cmd_min, params.omega_cmd_max);
  }
  *cost_bound = std::isfinite(c_best_) ? uniform(0.0, c_best_) : 0.0;
  return xs;
}

AoRrtPlanner::Extension AoRrtPlanner::bestCandidate(const State& x_near, const State& sample) {
  const auto& params = problem_.model.params();
  const auto& o = options_;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng_); };
  Extension best;
  double best_end = std::numeric_limits<double>::infinity();
  for (int k = 0; k < o.extension_candidates; ++k) {
    const double v_cmd = uniform(params.v_cmd_min, params.v_cmd_max);  // draws in a fixed order, any compiler
    const double omega_cmd = uniform(params.omega_cmd_min, params.omega_cmd_max);
    const Control u(v_cmd, omega_cmd);
    const int n = std::min(o.min_substeps + static_cast<int>(unit(rng_) * (o.max_substeps - o.min_substeps + 1)),
                           o.max_substeps);
    if (!evaluator_->reference(x_near, u, n, candidate_)) continue;
    const double d = stateDistance(candidate_.row(n).transpose(), sample, index_.weights());
    if (d < best_end) {
      best_end = d;
      best = Extension{u, n};
      std::swap(best_candidate_, candidate_);
    }
  }
  return best;
}

void AoRrtPlanner::insertNode(const Node& node) {
  nodes_.push_back(node);
  index_.add(node.x, node.cost);
  if (nodes_.size() % 1000 == 0)
    growth_.push_back({static_cast<std::int64_t>(nodes_.size()), stats_.iterations, timings_.total_s});
}

void AoRrtPlanner::pruneAbove(double c_best) {
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& nd = nodes_[i];
    if (!nd.pruned && nd.cost + heuristic(nd.x) >= c_best) {
      nd.pruned = true;
      index_.prune(static_cast<int>(i));
      ++stats_.pruned_nodes;
    }
  }
}

AoRrtResult AoRrtPlanner::plan(const std::function<bool()>& should_stop) {
  start();
  return grow(should_stop);
}

AoRrtResult AoRrtPlanner::grow(const std::function<bool()>& should_stop) {
  const auto t_call = Clock::now();
  const double t_before = timings_.total_s;  // search time of earlier calls
  auto search_time = [&] { return t_before + seconds(t_call, Clock::now()); };
  if (!started_) start();
  const auto& o = options_;
  const std::function<double()> now_s = search_time;
  const std::int64_t first_iteration = stats_.iterations;
  auto last_poll = t_call;
  bool cancelled = false;

  while (true) {
    const auto now = Clock::now();
    if (seconds(t_call, now) >= o.time_limit) break;
    if (o.max_iterations > 0 && stats_.iterations - first_iteration >= o.max_iterations) break;
    if (static_cast<int>(nodes_.size()) >= o.max_nodes) break;
    if (should_stop && seconds(last_poll, now) > 0.01) {
      last_poll = now;
      if (should_stop()) {
        cancelled = true;
        break;
      }
    }
    ++stats_.iterations;
    timings_.total_s = search_time();
    if (!iterate(now_s)) break;
  }
  timings_.total_s = search_time();
  return snapshot(cancelled);
}

bool AoRrtPlanner::iterate(const std::function<double()>& now_s) {
  const auto& o = options_;
  // 1. sample a state and a cost bound; 2. nearest in state-cost space
  double cs = 0.0;
  const State xs = sampleState(&cs);
  const auto t_nn = Clock::now();
  const int near = index_.nearest(xs, std::isfinite(c_best_), cs, o.cost_weight);
  timings_.nearest_s += seconds(t_nn, Clock::now());
  if (near < 0) return false;
  const State x_near = nodes_[near].x;
  const double c_near = nodes_[near].cost;

  // 3. best of k candidate extensions (nominal rollouts only)
  const auto t_ref = Clock::now();
  const Extension ext = bestCandidate(x_near, xs);
  timings_.reference_s += seconds(t_ref, Clock::now());
  if (ext.substeps == 0) {
    ++stats_.invalid_extensions;
    return true;
  }
  const State x_new = best_candidate_.row(ext.substeps).transpose();
  const double T = ext.substeps * problem_.model.params().dt;
  const double nominal_cost = nominalEdgeCost(o, ext.u, T);
  const double h_new = heuristic(x_new);
  if (c_near + nominal_cost + h_new >= c_best_) {
    ++stats_.bound_rejections;
    return true;
  }

  // 4. closed-loop ensemble under M, CVaR edge cost
  double edge_cvar = 0.0;
  if (o.risk_weight > 0.0) {
    const auto t_ens = Clock::now();
    evaluator_->track(best_candidate_, ext.u, ensemble_);
    timings_.ensemble_s += seconds(t_ens, Clock::now());
    ++stats_.ensemble_rollouts;
    edge_cvar = ensemble_.cvar;
  }
  const double edge_cost = edgeCost(o, ext.u, T, edge_cvar);
  const double c_new = c_near + edge_cost;
  if (c_new + h_new >= c_best_) {
    ++stats_.bound_rejections;
    return true;
  }
  insertNode(Node{x_new, c_new, near, ext.u, ext.substeps, edge_cvar, edge_cost, false});

  // 5. goal and pruning
  if (problem_.inGoal(x_new) && c_new < c_best_) acceptSolution(static_cast<int>(nodes_.size()) - 1, c_new, now_s());
  return true;
}

void AoRrtPlanner::acceptSolution(int index, double cost, double t_s) {
  c_best_ = cost;
  best_node_ = index;
  ++stats_.solutions;
  if (timings_.first_solution_s < 0.0) timings_.first_solution_s = t_s;
  trace_.push_back({t_s, stats_.iterations, c_best_});
  pruneAbove(c_best_);
}

AoRrtResult AoRrtPlanner::snapshot(bool cancelled) const {
  AoRrtResult result;
  result.stats = stats_;
  result.stats.nodes = static_cast<std::int64_t>(nodes_.size());
  result.timings = timings_;
  result.trace = trace_;
  result.growth = growth_;
  result.has_solution = best_node_ >= 0;
  result.status = cancelled             ? PlanStatus::kCancelled
                  : result.has_solution ? PlanStatus::kSolved
                                        : PlanStatus::kNoSolution;
  if (result.has_solution) {
    result.cost = c_best_;
    extractPath(best_node_, result);
  } else {
    result.states = problem_.start.transpose();
    result.dense.resize(1, 6);
    result.dense << 0.0, problem_.start.transpose();
  }
  return result;
}

void AoRrtPlanner::extractPath(int goal_node, AoRrtResult& out) const {
  std::vector<int> chain;
  for (int i = goal_node; i >= 0; i = nodes_[i].parent) chain.push_back(i);
  std::reverse(chain.begin(), chain.end());
  const int K = static_cast<int>(chain.size()) - 1;
  out.states.resize(K + 1, 5);
  out.controls.resize(K, 2);
  out.substeps.resize(K);
  out.durations.resize(K);
  out.edge_cvar.resize(K);
  out.edge_cost.resize(K);
  const double dt = problem_.model.params().dt;
  int total = 0;
  for (int k = 0; k < K; ++k) total += nodes_[chain[k + 1]].substeps;
  out.dense.resize(total + 1, 6);
  out.states.row(0) = nodes_[chain[0]].x.transpose();
  out.dense.row(0) << 0.0, nodes_[chain[0]].x.transpose();
  int row = 0;
  for (int k = 0; k < K; ++k) {
    const Node& nd = nodes_[chain[k + 1]];
    out.states.row(k + 1) = nd.x.transpose();
    out.controls.row(k) = nd.u.transpose();
    out.substeps[k] = nd.substeps;
    out.durations[k] = nd.substeps * dt;
    out.edge_cvar[k] = nd.edge_cvar;
    out.edge_cost[k] = nd.edge_cost;
    // dense substeps: re-simulate the nominal reference (deterministic, same arithmetic as planning)
    State x = out.states.row(k).transpose();
    for (int i = 1; i <= nd.substeps; ++i) {
      x = problem_.model.step(x, nd.u, dynamics::Disturbance::Zero());
      ++row;
      out.dense.row(row) << out.dense(row - 1, 0) + dt, x.transpose();
    }
  }
}

Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> AoRrtPlanner::treeNodes() const {
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> out(nodes_.size(), 6);
  for (std::size_t i = 0; i < nodes_.size(); ++i) out.row(i) << nodes_[i].x.transpose(), nodes_[i].cost;
  return out;
}

Eigen::VectorXi AoRrtPlanner::treeParents() const {
  Eigen::VectorXi out(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) out[i] = nodes_[i].parent;
  return out;
}

}  // namespace riskplan::planning
