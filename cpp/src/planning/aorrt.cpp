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

constexpr double kPi = 3.14159265358979323846;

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
    : problem_(problem), options_(options) {
  options_.validate();
}

double AoRrtPlanner::heuristic(const State& x) const {
  const auto& p = problem_.model.params();
  const double vmax = options_.speed_bound_factor * std::max(std::abs(p.v_cmd_max), std::abs(p.v_cmd_min));
  return options_.time_weight * std::max(0.0, problem_.goalDistance(x) - problem_.goal_tolerance_position) / vmax;
}

PlanResult AoRrtPlanner::plan(const std::function<bool()>& should_stop) {
  const auto t_start = Clock::now();
  const auto& params = problem_.model.params();
  const auto& o = options_;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng); };

  EdgeEvaluator evaluator(problem_, TrackingGains{o.k_x, o.k_y, o.k_theta}, o.alpha);
  EnsembleResult ensemble;
  Trajectory candidate, best_candidate;

  PlanResult result;
  const StateDistanceWeights weights{o.heading_weight, o.velocity_weight, o.yaw_rate_weight};
  StateCostNearest index(Eigen::Vector2d::Zero(), problem_.workspace, weights);
  nodes_.clear();
  nodes_.push_back(Node{problem_.start, 0.0, -1, Control::Zero(), 0, 0.0, 0.0, false});
  index.add(problem_.start, 0.0);
  double c_best = std::numeric_limits<double>::infinity();
  int best_node = -1;
  const double r = problem_.checker->robotRadius();
  const double W = problem_.workspace.x(), H = problem_.workspace.y();
  auto last_poll = t_start;
  bool cancelled = false;

  while (true) {
    const auto now = Clock::now();
    if (seconds(t_start, now) >= o.time_limit) break;
    if (o.max_iterations > 0 && result.stats.iterations >= o.max_iterations) break;
    if (static_cast<int>(nodes_.size()) >= o.max_nodes) break;
    if (should_stop && seconds(last_poll, now) > 0.01) {
      last_poll = now;
      if (should_stop()) {
        cancelled = true;
        break;
      }
    }
    ++result.stats.iterations;

    // 1. sample state and cost bound
    State xs;
    if (unit(rng) < o.goal_bias) {
      const double a = uniform(-kPi, kPi), rad = problem_.goal_tolerance_position * std::sqrt(unit(rng));
      xs << problem_.goal[0] + rad * std::cos(a), problem_.goal[1] + rad * std::sin(a),
          problem_.goal_tolerance_heading > 0.0
              ? problem_.goal[2] + uniform(-problem_.goal_tolerance_heading, problem_.goal_tolerance_heading)
              : uniform(-kPi, kPi),
          uniform(params.v_cmd_min, params.v_cmd_max), uniform(params.omega_cmd_min, params.omega_cmd_max);
    } else {
      xs << uniform(r, W - r), uniform(r, H - r), uniform(-kPi, kPi), uniform(params.v_cmd_min, params.v_cmd_max),
          uniform(params.omega_cmd_min, params.omega_cmd_max);
    }
    const bool bounded = std::isfinite(c_best);
    const double cs = bounded ? uniform(0.0, c_best) : 0.0;

    // 2. nearest in state-cost space
    const auto t_nn = Clock::now();
    const int near = index.nearest(xs, bounded, cs, o.cost_weight);
    result.timings.nearest_s += seconds(t_nn, Clock::now());
    if (near < 0) break;  // everything pruned: the bound is optimal within the tree
    const State x_near = nodes_[near].x;
    const double c_near = nodes_[near].cost;

    // 3. best of k candidate extensions (nominal rollouts only)
    const auto t_ref = Clock::now();
    Control best_u = Control::Zero();
    double best_end = std::numeric_limits<double>::infinity();
    int best_n = 0;
    for (int k = 0; k < o.extension_candidates; ++k) {
      const Control u(uniform(params.v_cmd_min, params.v_cmd_max), uniform(params.omega_cmd_min, params.omega_cmd_max));
      const int n = o.min_substeps + static_cast<int>(unit(rng) * (o.max_substeps - o.min_substeps + 1));
      const int n_clamped = std::min(n, o.max_substeps);
      if (!evaluator.reference(x_near, u, n_clamped, candidate)) continue;
      const double d = stateDistance(candidate.row(n_clamped).transpose(), xs, weights);
      if (d < best_end) {
        best_end = d;
        best_u = u;
        best_n = n_clamped;
        std::swap(best_candidate, candidate);
      }
    }
    result.timings.reference_s += seconds(t_ref, Clock::now());
    if (best_n == 0) {
      ++result.stats.invalid_extensions;
      continue;
    }
    const State x_new = best_candidate.row(best_n).transpose();
    const double T = best_n * params.dt;
    const double nominal_cost =
        (o.effort_weight_v * best_u[0] * best_u[0] + o.effort_weight_omega * best_u[1] * best_u[1]) * T +
        o.time_weight * T;
    const double h_new = heuristic(x_new);
    if (c_near + nominal_cost + h_new >= c_best) {
      ++result.stats.bound_rejections;
      continue;
    }

    // 4. closed-loop ensemble under M, CVaR edge cost
    double edge_cvar = 0.0;
    if (o.risk_weight > 0.0) {
      const auto t_ens = Clock::now();
      evaluator.track(best_candidate, best_u, ensemble);
      result.timings.ensemble_s += seconds(t_ens, Clock::now());
      ++result.stats.ensemble_rollouts;
      edge_cvar = ensemble.cvar;
    }
    const double edge_cost = nominal_cost + o.risk_weight * edge_cvar;
    const double c_new = c_near + edge_cost;
    if (c_new + h_new >= c_best) {
      ++result.stats.bound_rejections;
      continue;
    }
    nodes_.push_back(Node{x_new, c_new, near, best_u, best_n, edge_cvar, edge_cost, false});
    index.add(x_new, c_new);

    // 5. goal and pruning
    if (problem_.inGoal(x_new) && c_new < c_best) {
      c_best = c_new;
      best_node = static_cast<int>(nodes_.size()) - 1;
      ++result.stats.solutions;
      const double t = seconds(t_start, Clock::now());
      if (result.timings.first_solution_s < 0.0) result.timings.first_solution_s = t;
      result.trace.push_back({t, result.stats.iterations, c_best});
      for (std::size_t i = 0; i < nodes_.size(); ++i) {
        Node& nd = nodes_[i];
        if (!nd.pruned && nd.cost + heuristic(nd.x) >= c_best) {
          nd.pruned = true;
          index.prune(static_cast<int>(i));
          ++result.stats.pruned_nodes;
        }
      }
    }
  }

  result.stats.nodes = static_cast<std::int64_t>(nodes_.size());
  result.has_solution = best_node >= 0;
  result.status = cancelled ? PlanStatus::kCancelled : (result.has_solution ? PlanStatus::kSolved : PlanStatus::kNoSolution);
  if (result.has_solution) {
    result.cost = c_best;
    extractPath(best_node, result);
  } else {
    result.states = problem_.start.transpose();
    result.dense.resize(1, 6);
    result.dense << 0.0, problem_.start.transpose();
  }
  result.timings.total_s = seconds(t_start, Clock::now());
  return result;
}

void AoRrtPlanner::extractPath(int goal_node, PlanResult& out) const {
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
