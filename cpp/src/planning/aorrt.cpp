#include "riskplan/planning/aorrt.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::planning {
namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

using geometry::kPi;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::int64_t kNodesPerBatchSlot = 64;  // the batch is at most nodes / 64 iterations

bool sameShape(const geometry::Shape& a, const geometry::Shape& b) {
  if (a.index() != b.index()) return false;
  if (const auto* ca = std::get_if<geometry::Circle>(&a)) {
    const auto& cb = std::get<geometry::Circle>(b);
    return ca->center() == cb.center() && ca->radius() == cb.radius();
  }
  const auto& pa = std::get<geometry::ConvexPolygon>(a).vertices();
  const auto& pb = std::get<geometry::ConvexPolygon>(b).vertices();
  return pa == pb;
}

bool sameObstacle(const risk::Obstacle& a, const risk::Obstacle& b) {
  return a.sigma == b.sigma && sameShape(a.shape, b.shape);
}

/// The obstacles of `from` that `to` does not hold (exact comparison of shape and sigma).
std::vector<risk::Obstacle> missingFrom(const std::vector<risk::Obstacle>& from, const std::vector<risk::Obstacle>& to) {
  std::vector<risk::Obstacle> out;
  for (const auto& o : from)
    if (std::none_of(to.begin(), to.end(), [&](const risk::Obstacle& p) { return sameObstacle(o, p); }))
      out.push_back(o);
  return out;
}

}  // namespace

std::string toString(PlanStatus s) {
  switch (s) {
    case PlanStatus::kSolved: return "solved";
    case PlanStatus::kNoSolution: return "no_solution";
    case PlanStatus::kCancelled: return "cancelled";
  }
  return "unknown";
}

/// A thread's own workspace: its edge evaluator and trajectory buffers, and the time its work took.
struct AoRrtPlanner::Worker {
  Worker(const PlanningProblem& problem, const AoRrtOptions& o, double margin)
      : evaluator(problem, o.control, o.alpha, margin) {}
  EdgeEvaluator evaluator;
  Trajectory candidate, best;
  EnsembleResult ensemble;
  double ensemble_s = 0.0, reference_s = 0.0, nearest_s = 0.0;
};

AoRrtPlanner::AoRrtPlanner(const PlanningProblem& problem, AoRrtOptions options)
    : problem_(problem),
      options_(options),
      index_(Eigen::Vector2d::Zero(), problem.workspace, StateDistanceWeights{}) {  // rebuilt by clear()
  setOptions(options);
  clear();
}

AoRrtPlanner::~AoRrtPlanner() = default;

int AoRrtPlanner::threads() const { return pool_ ? pool_->size() : 1; }

void AoRrtPlanner::setOptions(const AoRrtOptions& options) {
  options.validate();
  const bool weights_changed = options.heading_weight != options_.heading_weight ||
                               options.velocity_weight != options_.velocity_weight ||
                               options.yaw_rate_weight != options_.yaw_rate_weight;
  const int threads = options.threads > 0 ? options.threads : hardwareThreads();
  if (options.batch != options_.batch || options.risk_weight != options_.risk_weight ||
      options.alpha != options_.alpha || !(options.control == options_.control))
    pending_.clear(), pending_next_ = 0;  // computed with the old options
  options_ = options;
  if (!pool_ || pool_->size() != threads) pool_ = std::make_unique<ThreadPool>(threads);
  rebuildEvaluators();
  if (!started_ || weights_changed) clear();  // the index is built for one distance
}

void AoRrtPlanner::rebuildEvaluators() {
  margin_ = problem_.holdableMargin(options_.clearance_margin);
  workers_.clear();
  for (int w = 0; w < threads(); ++w) workers_.push_back(std::make_unique<Worker>(problem_, options_, margin_));
}

void AoRrtPlanner::clear() {
  started_ = false;
  waypoints_.clear();
  pending_.clear();
  pending_next_ = 0;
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
  c_best_ = kInf;
  best_node_ = -1;
}

void AoRrtPlanner::start() {
  clear();
  started_ = true;
  rng_.seed(options_.seed);
  insertNode(Node{problem_.start, 0.0, -1, Control::Zero(), 0, 0.0, 0.0, 0.0, problem_.start.head<2>(), 0.0, false});
}

double AoRrtPlanner::heuristic(const State& x) const {
  const auto& p = problem_.model.params();
  const double vmax = options_.speed_bound_factor * std::max(std::abs(p.v_cmd_max), std::abs(p.v_cmd_min));
  return options_.time_weight * std::max(0.0, problem_.goalDistance(x) - problem_.goal_tolerance_position) / vmax;
}

AoRrtPlanner::Draw AoRrtPlanner::draw() {
  // the same draws, in the same order, as the sequential algorithm: the goal-bias coin, the sample, the cost
  // bound (once a solution exists), then (v_cmd, omega_cmd, substeps) of each candidate
  const auto& params = problem_.model.params();
  const auto& o = options_;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * unit(rng_); };
  const double r = problem_.checker->robotRadius();
  const double width = problem_.workspace.x(), height = problem_.workspace.y();
  Draw d;
  if (!waypoints_.empty() && unit(rng_) < o.waypoint_bias) {  // no draw for a fresh tree: its stream is unchanged
    d.xs = waypoints_[std::min(waypoints_.size() - 1, static_cast<std::size_t>(unit(rng_) * waypoints_.size()))];
  } else if (unit(rng_) < o.goal_bias) {
    const double a = uniform(-kPi, kPi), rad = problem_.goal_tolerance_position * std::sqrt(unit(rng_));
    d.xs << problem_.goal[0] + rad * std::cos(a), problem_.goal[1] + rad * std::sin(a),
        problem_.goal_tolerance_heading > 0.0
            ? problem_.goal[2] + uniform(-problem_.goal_tolerance_heading, problem_.goal_tolerance_heading)
            : uniform(-kPi, kPi),
        uniform(params.v_cmd_min, params.v_cmd_max), uniform(params.omega_cmd_min, params.omega_cmd_max);
  } else {
    d.xs << uniform(r, width - r), uniform(r, height - r), uniform(-kPi, kPi),
        uniform(params.v_cmd_min, params.v_cmd_max), uniform(params.omega_cmd_min, params.omega_cmd_max);
  }
  d.bounded = std::isfinite(c_best_);
  d.cs = d.bounded ? uniform(0.0, c_best_) : 0.0;
  d.candidates.resize(o.extension_candidates);
  for (auto& c : d.candidates) {
    const double v_cmd = uniform(params.v_cmd_min, params.v_cmd_max);  // draws in a fixed order, any compiler
    const double omega_cmd = uniform(params.omega_cmd_min, params.omega_cmd_max);
    c.u = Control(v_cmd, omega_cmd);
    c.n = std::min(o.min_substeps + static_cast<int>(unit(rng_) * (o.max_substeps - o.min_substeps + 1)),
                   o.max_substeps);
  }
  return d;
}

bool AoRrtPlanner::makeNode(int parent, const State& from, const Control& u, int n, Worker& w, Node& out) const {
  const auto t_ref = Clock::now();
  const bool ok = w.evaluator.reference(from, u, n, w.best);
  w.reference_s += seconds(t_ref, Clock::now());
  if (!ok) return false;
  const double T = n * problem_.model.params().dt;
  out = Node{w.best.row(n).transpose(), 0.0, parent, u, n, 0.0, 0.0, 0.0, Eigen::Vector2d::Zero(), 0.0, false};
  if (!chanceHolds(nodes_[parent], w.best, out)) return false;
  if (options_.risk_weight > 0.0) {
    const auto t_ens = Clock::now();
    w.evaluator.track(w.best, u, w.ensemble);
    w.ensemble_s += seconds(t_ens, Clock::now());
    out.edge_cvar = w.ensemble.cvar;
    out.spread = w.ensemble.spread;
  }
  out.edge_cost = edgeCost(options_, u, T, out.edge_cvar);
  const Eigen::Vector2d lo = w.best.leftCols<2>().colwise().minCoeff(), hi = w.best.leftCols<2>().colwise().maxCoeff();
  out.center = 0.5 * (lo + hi);
  out.reach = ((w.best.leftCols<2>().rowwise() - out.center.transpose()).rowwise().norm()).maxCoeff();
  return true;
}

bool AoRrtPlanner::chanceHolds(const Node& parent, const Trajectory& ref, Node& node) const {
  if (!budgetOn()) return true;
  node.edge_near = nearClearances(*problem_.field, ref.leftCols<2>());
  node.path_near = mergeNear(parent.path_near, node.edge_near);
  node.chance = nominalRisk(*problem_.field, node.path_near);
  return node.chance <= options_.risk_budget;
}

void AoRrtPlanner::refreshChance() {
  if (!budgetOn()) return;
  for (auto& nd : nodes_) {
    if (nd.parent < 0) {
      nd.edge_near.clear();
      nd.path_near.clear();
      nd.chance = 0.0;
      continue;
    }
    nd.path_near = mergeNear(nodes_[nd.parent].path_near, nd.edge_near);  // parents come first
    nd.chance = nominalRisk(*problem_.field, nd.path_near);
  }
}

void AoRrtPlanner::evaluate(const Draw& d, double c_best, Outcome& out, Worker& w) const {
  const auto& o = options_;
  const auto t_nn = Clock::now();
  out.near = index_.nearest(d.xs, d.bounded, d.cs, o.cost_weight);
  w.nearest_s += seconds(t_nn, Clock::now());
  if (out.near < 0) {
    out.kind = Outcome::kNoNode;
    return;
  }
  const Node& near = nodes_[out.near];
  // the best of k candidate extensions (nominal rollouts only)
  const auto t_ref = Clock::now();
  int chosen = -1;
  double best_end = kInf;
  for (int k = 0; k < static_cast<int>(d.candidates.size()); ++k) {
    const Candidate& c = d.candidates[k];
    if (!w.evaluator.reference(near.x, c.u, c.n, w.candidate)) continue;
    const double dist = stateDistance(w.candidate.row(c.n).transpose(), d.xs, index_.weights());
    if (dist < best_end) {
      best_end = dist;
      chosen = k;
      std::swap(w.best, w.candidate);
    }
  }
  w.reference_s += seconds(t_ref, Clock::now());
  if (chosen < 0) {
    out.kind = Outcome::kInvalid;
    return;
  }
  const Candidate& c = d.candidates[chosen];
  const double T = c.n * problem_.model.params().dt;
  Node& node = out.node;
  node = Node{w.best.row(c.n).transpose(), 0.0, out.near, c.u, c.n, 0.0, 0.0, 0.0, Eigen::Vector2d::Zero(), 0.0, false};
  out.nominal = nominalEdgeCost(o, c.u, T);
  out.h = heuristic(node.x);
  out.tracked = false;
  if (near.cost + out.nominal + out.h >= c_best) {  // the bound at the batch start; apply() checks it again
    out.kind = Outcome::kBound;
    return;
  }
  if (!chanceHolds(near, w.best, node)) {  // before the ensemble: a branch that cannot meet the budget
    out.kind = Outcome::kChance;
    return;
  }
  // closed-loop ensemble under M, CVaR edge cost
  if (o.risk_weight > 0.0) {
    const auto t_ens = Clock::now();
    w.evaluator.track(w.best, c.u, w.ensemble);
    w.ensemble_s += seconds(t_ens, Clock::now());
    node.edge_cvar = w.ensemble.cvar;
    node.spread = w.ensemble.spread;
    out.tracked = true;
  }
  node.edge_cost = edgeCost(o, c.u, T, node.edge_cvar);
  const Eigen::Vector2d lo = w.best.leftCols<2>().colwise().minCoeff(), hi = w.best.leftCols<2>().colwise().maxCoeff();
  node.center = 0.5 * (lo + hi);
  node.reach = ((w.best.leftCols<2>().rowwise() - node.center.transpose()).rowwise().norm()).maxCoeff();
  out.kind = Outcome::kReady;
}

bool AoRrtPlanner::apply(const Outcome& out, const std::function<double()>& now_s) {
  switch (out.kind) {
    case Outcome::kNoNode: return false;
    case Outcome::kInvalid: ++stats_.invalid_extensions; return true;
    case Outcome::kBound: ++stats_.bound_rejections; return true;
    case Outcome::kChance: ++stats_.chance_pruned; return true;
    case Outcome::kReady: break;
  }
  if (out.tracked) ++stats_.ensemble_rollouts;
  const Node& near = nodes_[out.near];
  if (near.pruned || near.cost + out.nominal + out.h >= c_best_) {  // pruned or bounded by an earlier insertion
    ++stats_.bound_rejections;
    return true;
  }
  Node node = out.node;
  node.cost = near.cost + node.edge_cost;
  if (node.cost + out.h >= c_best_) {
    ++stats_.bound_rejections;
    return true;
  }
  insertNode(node);
  // goal and pruning
  if (problem_.inGoal(node.x) && node.cost < c_best_)
    acceptSolution(static_cast<int>(nodes_.size()) - 1, node.cost, now_s());
  return true;
}

void AoRrtPlanner::insertNode(const Node& node) {
  nodes_.push_back(node);
  index_.add(node.x, node.cost);
  if (node.pruned) index_.prune(static_cast<int>(nodes_.size()) - 1);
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

void AoRrtPlanner::acceptSolution(int index, double cost, double t_s) {
  c_best_ = cost;
  best_node_ = index;
  ++stats_.solutions;
  if (timings_.first_solution_s < 0.0) timings_.first_solution_s = t_s;
  trace_.push_back({t_s, stats_.iterations, c_best_});
  pruneAbove(c_best_);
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
  bool cancelled = false, done = false;
  std::vector<Draw> draws;
  for (auto& w : workers_) w->ensemble_s = w->reference_s = w->nearest_s = 0.0;

  auto budget_spent = [&] {
    return o.max_iterations > 0 && stats_.iterations - first_iteration >= o.max_iterations;
  };
  while (!done && !budget_spent()) {
    const auto now = Clock::now();
    if (seconds(t_call, now) >= o.time_limit) break;
    if (static_cast<int>(nodes_.size()) >= o.max_nodes) break;
    if (should_stop && seconds(last_poll, now) > 0.01) {
      last_poll = now;
      if (should_stop()) {
        cancelled = true;
        break;
      }
    }
    if (pending_next_ >= pending_.size()) {
      // the batch grows with the tree, up to options.batch: a small tree extends mostly from the same few nodes,
      // and a batch's iterations cannot extend each other's nodes (a function of the tree size: deterministic)
      const std::size_t batch = static_cast<std::size_t>(
          std::min<std::int64_t>(o.batch, std::max<std::int64_t>(1, nodes_.size() / kNodesPerBatchSlot)));
      // 1. the batch's random numbers, in order; 2. every iteration against the tree as it stands, in parallel
      draws.resize(batch);
      for (auto& d : draws) d = draw();
      pending_.assign(batch, Outcome{});
      pending_next_ = 0;
      const double c_best = c_best_;
      pool_->parallelFor(static_cast<int>(batch),
                         [&](int i, int worker) { evaluate(draws[i], c_best, pending_[i], *workers_[worker]); });
    }
    // 3. insert in order; what the iteration budget leaves of the batch waits for the next grow(), so that two
    // calls of N iterations build the tree one call of 2 N builds
    while (pending_next_ < pending_.size() && !budget_spent()) {
      if (static_cast<int>(nodes_.size()) >= o.max_nodes) {
        done = true;
        break;
      }
      ++stats_.iterations;
      timings_.total_s = search_time();
      if (!apply(pending_[pending_next_++], now_s)) {  // the whole tree is pruned: the bound is optimal within it
        done = true;
        break;
      }
    }
  }
  for (const auto& w : workers_) {
    timings_.ensemble_s += w->ensemble_s;
    timings_.reference_s += w->reference_s;
    timings_.nearest_s += w->nearest_s;
  }
  timings_.total_s = search_time();
  return snapshot(cancelled);
}

// ---- replanning ------------------------------------------------------------------------------------------------

std::vector<int> AoRrtPlanner::bestChain() const {
  std::vector<int> chain;
  for (int i = best_node_; i >= 0; i = nodes_[i].parent) chain.push_back(i);
  std::reverse(chain.begin(), chain.end());
  return chain;
}

void AoRrtPlanner::refreshBest() {
  c_best_ = kInf;
  best_node_ = -1;
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    if (problem_.inGoal(nodes_[i].x) && nodes_[i].cost < c_best_) {
      c_best_ = nodes_[i].cost;
      best_node_ = static_cast<int>(i);
    }
}

void AoRrtPlanner::compact(const std::vector<char>& keep, double cost_offset) {
  pending_.clear();  // computed against the old tree
  pending_next_ = 0;
  std::vector<int> renumber(nodes_.size(), -1);
  std::vector<Node> kept;
  kept.reserve(std::count(keep.begin(), keep.end(), 1));
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (!keep[i]) continue;
    Node nd = nodes_[i];
    nd.parent = nd.parent >= 0 ? renumber[nd.parent] : -1;
    nd.cost -= cost_offset;
    nd.pruned = false;
    renumber[i] = static_cast<int>(kept.size());
    kept.push_back(nd);
  }
  nodes_.swap(kept);
  std::vector<Node>().swap(kept);  // the dropped nodes' memory goes back
  refreshBest();
  const auto& params = problem_.model.params();
  index_ = StateCostNearest(Eigen::Vector2d::Zero(), problem_.workspace,
                            StateDistanceWeights{options_.heading_weight, options_.velocity_weight,
                                                 options_.yaw_rate_weight},
                            params.v_cmd_min, params.v_cmd_max);
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    Node& nd = nodes_[i];
    index_.add(nd.x, nd.cost);
    if (std::isfinite(c_best_) && nd.cost + heuristic(nd.x) >= c_best_) {
      nd.pruned = true;
      index_.prune(static_cast<int>(i));
    }
  }
  refreshChance();  // a new root: the driven prefix no longer counts
}

ReplanReport AoRrtPlanner::seed(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& controls,
                                const Eigen::Ref<const Eigen::VectorXi>& substeps) {
  const auto t0 = Clock::now();
  if (controls.rows() != substeps.size())
    throw std::invalid_argument("seed: expected one substep count per control, got " + std::to_string(substeps.size()) +
                                " for " + std::to_string(controls.rows()));
  for (Eigen::Index k = 0; k < substeps.size(); ++k)
    if (substeps[k] < 1) throw std::invalid_argument("seed: edge " + std::to_string(k) + " has no substeps");
  dynamics::requireFinite("seed: controls", controls);
  if (!started_) start();
  pending_.clear();  // computed without the seeded nodes
  pending_next_ = 0;
  ReplanReport report;
  int parent = 0;
  Worker& w = *workers_[0];
  for (Eigen::Index k = 0; k < controls.rows(); ++k) {
    if (static_cast<int>(nodes_.size()) >= options_.max_nodes) break;
    Node node;
    if (!makeNode(parent, nodes_[parent].x, controls.row(k).transpose(), substeps[k], w, node)) break;
    node.cost = nodes_[parent].cost + node.edge_cost;
    node.pruned = std::isfinite(c_best_) && node.cost + heuristic(node.x) >= c_best_;
    if (options_.risk_weight > 0.0) ++stats_.ensemble_rollouts;
    insertNode(node);
    parent = static_cast<int>(nodes_.size()) - 1;
    ++report.seeded;
    if (problem_.inGoal(node.x) && node.cost < c_best_) {
      acceptSolution(parent, node.cost, timings_.total_s);
      break;
    }
  }
  stats_.seeded_nodes += report.seeded;
  report.kept = static_cast<std::int64_t>(nodes_.size());
  report.has_solution = best_node_ >= 0;
  report.cost = report.has_solution ? c_best_ : 0.0;
  report.time_s = seconds(t0, Clock::now());
  return report;
}

ReplanReport AoRrtPlanner::advance(const State& x, double time_s) {
  const auto t0 = Clock::now();
  dynamics::requireFinite("advance: state", x);
  if (!problem_.checker->insideWorkspace(x.head<2>()))
    throw std::invalid_argument("advance: the state's position (" + std::to_string(x[0]) + ", " + std::to_string(x[1]) +
                                ") m is outside the workspace");
  if (!std::isfinite(time_s) || time_s < 0.0)
    throw std::invalid_argument("advance: time must be finite and >= 0 s, got " + std::to_string(time_s));
  ReplanReport report;
  const std::int64_t before = static_cast<std::int64_t>(nodes_.size());
  const double dt = problem_.model.params().dt;
  // where the committed prefix ends on the best path: a knot, or substep s of edge `edge`
  const std::vector<int> chain = started_ ? bestChain() : std::vector<int>{};
  int knot = -1, edge = -1, s = 0;
  State on_path = x;
  if (chain.size() >= 2) {
    double t = 0.0;
    knot = chain.back();
    for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
      const Node& child = nodes_[chain[k + 1]];
      const int step = static_cast<int>(std::lround((time_s - t) / dt));
      if (step <= 0) {
        knot = chain[k];
        break;
      }
      if (step < child.substeps) {
        knot = -1;
        edge = chain[k + 1];
        s = step;
        break;
      }
      t += child.substeps * dt;
    }
    if (knot >= 0) {
      on_path = nodes_[knot].x;
    } else {
      Trajectory ref;
      workers_[0]->evaluator.reference(nodes_[nodes_[edge].parent].x, nodes_[edge].u, s, ref);
      on_path = ref.row(ref.rows() - 1).transpose();
    }
  }
  std::vector<int> rest_edges;  // the path's edges, replayed below when x is off the path
  if (chain.size() >= 2) {
    for (std::size_t k = 1; k < chain.size(); ++k) rest_edges.push_back(chain[k]);
  }
  problem_.start = x;
  const bool on = chain.size() >= 2 && (x - on_path).cwiseAbs().maxCoeff() <= 1e-9;
  std::vector<State> ahead;  // the old best path's knots after the committed prefix: the next waypoint cache
  {
    double t = 0.0;
    for (std::size_t k = 1; k < chain.size(); ++k) {
      t += nodes_[chain[k]].substeps * dt;
      if (t > time_s + 0.5 * dt) ahead.push_back(nodes_[chain[k]].x);
    }
  }
  if (on && knot >= 0) {
    // the knot becomes the root; its subtree stays
    std::vector<char> keep(nodes_.size(), 0);
    keep[knot] = 1;
    for (std::size_t i = knot + 1; i < nodes_.size(); ++i) keep[i] = nodes_[i].parent >= 0 && keep[nodes_[i].parent];
    const double offset = nodes_[knot].cost;
    nodes_[knot].parent = -1;
    nodes_[knot].x = x;
    compact(keep, offset);
    nodes_[0].u = Control::Zero();
    nodes_[0].substeps = 0;
    nodes_[0].edge_cvar = nodes_[0].edge_cost = nodes_[0].spread = 0.0;
    report.reconnected = true;
  } else if (on) {
    // x inside edge `edge`: x is the new root, joined to the edge's end by the rest of that edge
    Node& child = nodes_[edge];
    const int remaining = child.substeps - s;
    Node joined;
    rebuildEvaluators();  // the margin holdable from the new root
    if (makeNode(0, x, child.u, remaining, *workers_[0], joined) &&
        (joined.x - child.x).cwiseAbs().maxCoeff() <= 1e-9) {
      std::vector<char> keep(nodes_.size(), 0);
      keep[edge] = 1;
      for (std::size_t i = edge + 1; i < nodes_.size(); ++i) keep[i] = nodes_[i].parent >= 0 && keep[nodes_[i].parent];
      const double offset = nodes_[edge].cost - joined.edge_cost;  // the child's new cost is the joined edge's
      child.parent = -1;
      child.substeps = joined.substeps;
      child.edge_cvar = joined.edge_cvar;
      child.edge_cost = joined.edge_cost;
      child.spread = joined.spread;
      child.center = joined.center;
      child.reach = joined.reach;
      child.edge_near = joined.edge_near;
      if (options_.risk_weight > 0.0) ++stats_.ensemble_rollouts;
      compact(keep, offset);
      // the root goes in front; every kept index moves up by one
      Node root{x, 0.0, -1, Control::Zero(), 0, 0.0, 0.0, 0.0, x.head<2>(), 0.0, false};
      for (auto& nd : nodes_) nd.parent = nd.parent >= 0 ? nd.parent + 1 : 0;
      nodes_.insert(nodes_.begin(), root);
      compact(std::vector<char>(nodes_.size(), 1), 0.0);
      report.reconnected = true;
    }
  }
  if (!report.reconnected) {
    // x is off the path (or no path yet): a new root alone, then the rest of the path replayed from it
    Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> u;
    Eigen::VectorXi n;
    if (chain.size() >= 2) {
      // the path's edges after the committed prefix; inside an edge, its remaining substeps first
      std::vector<std::pair<Control, int>> replay;
      double t = 0.0;
      for (int e : rest_edges) {
        const Node& nd = nodes_[e];
        const double end = t + nd.substeps * dt;
        if (end > time_s + 0.5 * dt) {
          const int done_steps = std::max(0, static_cast<int>(std::lround((time_s - t) / dt)));
          replay.emplace_back(nd.u, nd.substeps - std::min(done_steps, nd.substeps - 1));
        }
        t = end;
      }
      u.resize(static_cast<Eigen::Index>(replay.size()), 2);
      n.resize(static_cast<Eigen::Index>(replay.size()));
      for (std::size_t k = 0; k < replay.size(); ++k) {
        u.row(k) = replay[k].first.transpose();
        n[k] = replay[k].second;
      }
    }
    const TreeStats stats = stats_;
    const Timings timings = timings_;
    const auto trace = trace_;
    const auto growth = growth_;
    const std::mt19937_64 rng = rng_;
    clear();
    rebuildEvaluators();
    started_ = true;
    rng_ = rng;  // the random stream goes on
    stats_ = stats;
    timings_ = timings;
    trace_ = trace;
    growth_ = growth;
    insertNode(Node{x, 0.0, -1, Control::Zero(), 0, 0.0, 0.0, 0.0, x.head<2>(), 0.0, false});
    if (u.rows() > 0) report.seeded = seed(u, n).seeded;
  } else {
    rebuildEvaluators();
  }
  if (!ahead.empty()) waypoints_ = ahead;
  report.kept = static_cast<std::int64_t>(nodes_.size()) - report.seeded;
  report.dropped = std::max<std::int64_t>(0, before - report.kept);
  stats_.kept_nodes = report.kept;
  stats_.dropped_nodes += report.dropped;
  report.has_solution = best_node_ >= 0;
  report.cost = report.has_solution ? c_best_ : 0.0;
  report.time_s = seconds(t0, Clock::now());
  return report;
}

ReplanReport AoRrtPlanner::updateObstacles(const risk::ObstacleField& field) {
  const auto t0 = Clock::now();
  if (field.robotRadius() != problem_.field->robotRadius())
    throw std::invalid_argument("updateObstacles: the rover radius must stay " +
                                std::to_string(problem_.field->robotRadius()) + " m, got " +
                                std::to_string(field.robotRadius()));
  ReplanReport report;
  const auto& old_obstacles = problem_.field->obstacles();
  const std::vector<risk::Obstacle> added = missingFrom(field.obstacles(), old_obstacles);
  const std::vector<risk::Obstacle> removed = missingFrom(old_obstacles, field.obstacles());
  std::vector<int> to_new(old_obstacles.size(), -1);  // an unchanged obstacle's index in the new field
  for (std::size_t i = 0; i < old_obstacles.size(); ++i)
    for (std::size_t j = 0; j < field.obstacles().size(); ++j)
      if (sameObstacle(old_obstacles[i], field.obstacles()[j])) {
        to_new[i] = static_cast<int>(j);
        break;
      }
  problem_.field = std::make_shared<const risk::ObstacleField>(field);
  problem_.checker = std::make_shared<const collision::FootprintChecker>(*problem_.field, problem_.workspace);
  rebuildEvaluators();  // they hold the problem's field; the margin holdable from the root may change too
  if (!started_ || (added.empty() && removed.empty())) {
    report.kept = static_cast<std::int64_t>(nodes_.size());
    report.has_solution = best_node_ >= 0;
    report.cost = report.has_solution ? c_best_ : 0.0;
    report.time_s = seconds(t0, Clock::now());
    return report;
  }
  const double kappa = risk::cvarKappa(options_.alpha);
  const double r = problem_.field->robotRadius();
  // a changed obstacle's rover-disc clearance from an edge's reference disc (a lower bound along the reference)
  auto clearance = [&](const risk::Obstacle& o, const Node& nd) {
    return geometry::signedDistance(o.shape, nd.center) - nd.reach - r;
  };
  if (best_node_ >= 0) {  // the path before the change: the waypoint cache of the search that follows
    waypoints_.clear();
    for (int i : bestChain()) if (i != 0) waypoints_.push_back(nodes_[i].x);
  }
  std::vector<char> alive(nodes_.size(), 1);
  Worker& w = *workers_[0];
  for (std::size_t i = 1; i < nodes_.size(); ++i) {
    Node& nd = nodes_[i];
    if (!alive[nd.parent]) {
      alive[i] = 0;
      continue;
    }
    const Node& parent = nodes_[nd.parent];
    bool recheck = false, recost = false, rechance = false;
    // the changed obstacles the edge's ensemble may feel: within spread + kappa sigma of its reference disc.
    // A removal only lowers a CVaR, so an edge at CVaR 0 cannot feel one.
    std::vector<const risk::Obstacle*> feel;
    for (const auto& o : added) {
      const double c = clearance(o, nd);
      recheck = recheck || c < margin_ + 1e-9;
      if (options_.risk_weight > 0.0 && c - nd.spread - kappa * o.sigma < 1e-9) feel.push_back(&o);
      rechance = rechance || (budgetOn() && c < kNearSigmas * o.sigma);
    }
    if (nd.edge_cvar > 0.0)
      for (const auto& o : removed)
        if (options_.risk_weight > 0.0 && clearance(o, nd) - nd.spread - kappa * o.sigma < 1e-9) feel.push_back(&o);
    if (!feel.empty() && !recheck && !rechance) {
      // the finer test on the reference's substeps (every tracked rollout stays within spread of its substep):
      // a nominal rollout instead of M tracked ones
      if (!w.evaluator.reference(parent.x, nd.u, nd.substeps, w.candidate)) {
        recheck = true;
      } else {
        for (const risk::Obstacle* o : feel) {
          double c = kInf;
          for (Eigen::Index k = 0; k < w.candidate.rows(); ++k)
            c = std::min(c, geometry::signedDistance(o->shape, w.candidate.row(k).head<2>().transpose()) - r);
          recost = recost || c - nd.spread - kappa * o->sigma < 1e-9;
        }
      }
    }
    recost = recost || ((recheck || rechance) && !feel.empty());
    if (budgetOn()) {  // the edge's near obstacles in the new field's numbering; removed ones go
      std::vector<NearClearance> mapped;
      for (const auto& n : nd.edge_near)
        if (to_new[n.obstacle] >= 0) mapped.push_back({to_new[n.obstacle], n.clearance});
      std::sort(mapped.begin(), mapped.end(), [](const auto& a, const auto& b) { return a.obstacle < b.obstacle; });
      nd.edge_near = std::move(mapped);
    }
    if (recheck || recost || rechance) {
      Node fresh;
      ++report.rechecked;
      if (!makeNode(nd.parent, parent.x, nd.u, nd.substeps, w, fresh)) {
        alive[i] = 0;  // the edge now meets an obstacle, or its path the budget: it goes, with its subtree
        continue;
      }
      nd.edge_near = fresh.edge_near;
      if (recost) {
        ++report.recosted;
        if (options_.risk_weight > 0.0) ++stats_.ensemble_rollouts;
        nd.edge_cvar = fresh.edge_cvar;
        nd.edge_cost = fresh.edge_cost;
        nd.spread = fresh.spread;
      }
    }
    nd.cost = parent.cost + nd.edge_cost;  // parents come first: the costs are honest down the tree
    if (budgetOn()) {
      nd.path_near = mergeNear(parent.path_near, nd.edge_near);
      nd.chance = nominalRisk(*problem_.field, nd.path_near);
      if (nd.chance > options_.risk_budget) {  // a new obstacle put the path over the budget
        alive[i] = 0;
        ++stats_.chance_pruned;
      }
    }
  }
  const std::int64_t before = static_cast<std::int64_t>(nodes_.size());
  compact(alive, 0.0);
  report.kept = static_cast<std::int64_t>(nodes_.size());
  report.dropped = before - report.kept;
  stats_.dropped_nodes += report.dropped;
  stats_.rechecked_edges += report.rechecked;
  stats_.recosted_edges += report.recosted;
  report.has_solution = best_node_ >= 0;
  report.cost = report.has_solution ? c_best_ : 0.0;
  if (report.has_solution) trace_.push_back({timings_.total_s, stats_.iterations, c_best_});
  report.time_s = seconds(t0, Clock::now());
  return report;
}

// ---- results ---------------------------------------------------------------------------------------------------

AoRrtResult AoRrtPlanner::result() const { return snapshot(false); }

AoRrtResult AoRrtPlanner::snapshot(bool cancelled) const {
  AoRrtResult result;
  result.stats = stats_;
  result.stats.nodes = static_cast<std::int64_t>(nodes_.size());
  result.timings = timings_;
  result.trace = trace_;
  result.growth = growth_;
  result.threads = threads();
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
  out.nominal_risk = nominalRisk(*problem_.field, out.dense.middleCols<2>(1));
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

Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> AoRrtPlanner::treeControls() const {
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> out(nodes_.size(), 2);
  for (std::size_t i = 0; i < nodes_.size(); ++i) out.row(i) = nodes_[i].u.transpose();
  return out;
}

Eigen::VectorXi AoRrtPlanner::treeSubsteps() const {
  Eigen::VectorXi out(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) out[i] = nodes_[i].substeps;
  return out;
}

Eigen::VectorXd AoRrtPlanner::treeEdgeCosts() const {
  Eigen::VectorXd out(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) out[i] = nodes_[i].edge_cost;
  return out;
}

}  // namespace riskplan::planning
