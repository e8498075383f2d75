// AO-RRT's search: the tree grown in batches (planning/aorrt.hpp); replanning is aorrt_replan.cpp, the results
// and the tree's arrays aorrt_views.cpp.
#include "riskplan/planning/aorrt.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "aorrt_worker.hpp"
#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::planning {
namespace {

using namespace aorrt_detail;  // Clock, seconds, kInf
using geometry::kPi;

constexpr std::int64_t kNodesPerBatchSlot = 64;  // the batch is at most nodes / 64 iterations

}  // namespace

std::string toString(PlanStatus s) {
  switch (s) {
    case PlanStatus::kSolved: return "solved";
    case PlanStatus::kNoSolution: return "no_solution";
    case PlanStatus::kCancelled: return "cancelled";
  }
  return "unknown";
}

AoRrtPlanner::Node AoRrtPlanner::Node::root(const State& x) {
  Node nd;
  nd.x = x;
  nd.edge.center = x.head<2>();
  return nd;
}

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
      options.alpha != options_.alpha || options.unknown_cost_per_m != options_.unknown_cost_per_m ||
      !(options.control == options_.control))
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

StateCostNearest AoRrtPlanner::emptyIndex() const {
  const auto& params = problem_.model.params();
  return StateCostNearest(Eigen::Vector2d::Zero(), problem_.workspace,
                          StateDistanceWeights{options_.heading_weight, options_.velocity_weight,
                                               options_.yaw_rate_weight},
                          params.v_cmd_min, params.v_cmd_max);
}

void AoRrtPlanner::setGuide(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& xy) {
  if (!xy.allFinite()) throw std::invalid_argument("setGuide: the guide's positions must be finite");
  const auto& p = problem_.model.params();
  guide_.clear();
  for (Eigen::Index i = 0; i < xy.rows(); ++i) {
    const Eigen::Index j = std::min<Eigen::Index>(i + 1, xy.rows() - 1), h = j > i ? i : std::max<Eigen::Index>(0, i - 1);
    const double dx = xy(j, 0) - xy(h, 0), dy = xy(j, 1) - xy(h, 1);
    State x;
    x << xy(i, 0), xy(i, 1), (dx == 0.0 && dy == 0.0) ? 0.0 : std::atan2(dy, dx), 0.5 * p.v_cmd_max, 0.0;
    guide_.push_back(x);
  }
}

void AoRrtPlanner::clear() {
  started_ = false;
  waypoints_.clear();
  pending_.clear();
  pending_next_ = 0;
  nodes_.clear();
  index_ = emptyIndex();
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
  insertNode(Node::root(problem_.start));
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
  const std::size_t cached = waypoints_.size(), pool = cached + guide_.size();
  if (pool > 0 && unit(rng_) < o.waypoint_bias) {  // no draw without cache or guide: a fresh tree's stream is unchanged
    const std::size_t k = std::min(pool - 1, static_cast<std::size_t>(unit(rng_) * pool));
    d.xs = k < cached ? waypoints_[k] : guide_[k - cached];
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

bool AoRrtPlanner::finishEdge(Edge& edge, Worker& w) const {
  bool tracked = false;
  if (options_.risk_weight > 0.0) {
    const auto t_ens = Clock::now();
    w.evaluator.track(w.best, edge.u, w.ensemble);
    w.ensemble_s += seconds(t_ens, Clock::now());
    edge.cvar = w.ensemble.cvar;
    edge.spread = w.ensemble.spread;
    tracked = true;
  }
  edge.unknown_m = problem_.unknown->lengthInside(w.best);
  edge.cost = edgeCost(options_, edge.u, edge.substeps * problem_.model.params().dt, edge.cvar, edge.unknown_m);
  const Eigen::Vector2d lo = w.best.leftCols<2>().colwise().minCoeff(), hi = w.best.leftCols<2>().colwise().maxCoeff();
  edge.center = 0.5 * (lo + hi);
  edge.reach = ((w.best.leftCols<2>().rowwise() - edge.center.transpose()).rowwise().norm()).maxCoeff();
  return tracked;
}

bool AoRrtPlanner::makeNode(int parent, const State& from, const Control& u, int n, Worker& w, Node& out) const {
  const auto t_ref = Clock::now();
  const bool ok = w.evaluator.reference(from, u, n, w.best);
  w.reference_s += seconds(t_ref, Clock::now());
  if (!ok) return false;
  out = Node{};
  out.x = w.best.row(n).transpose();
  out.parent = parent;
  out.edge.u = u;
  out.edge.substeps = n;
  if (!chanceHolds(nodes_[parent], w.best, out)) return false;
  finishEdge(out.edge, w);
  return true;
}

bool AoRrtPlanner::chanceHolds(const Node& parent, const Trajectory& ref, Node& node) const {
  if (!chanceOn()) return true;
  node.edge.near = nearClearances(*problem_.field, ref.leftCols<2>());
  node.path_near = mergeNear(parent.path_near, node.edge.near);
  node.chance = nominalRisk(*problem_.field, node.path_near);
  return node.chance <= options_.chance_bound;
}

void AoRrtPlanner::refreshChance() {
  if (!chanceOn()) return;
  for (auto& nd : nodes_) {
    if (nd.parent < 0) {
      nd.edge.near.clear();
      nd.path_near.clear();
      nd.chance = 0.0;
      continue;
    }
    nd.path_near = mergeNear(nodes_[nd.parent].path_near, nd.edge.near);  // parents come first
    nd.chance = nominalRisk(*problem_.field, nd.path_near);
  }
}

int AoRrtPlanner::chooseCandidate(const Draw& d, const Node& near, Worker& w) const {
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
  return chosen;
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
  const int chosen = chooseCandidate(d, near, w);  // the best of k candidate extensions
  if (chosen < 0) {
    out.kind = Outcome::kInvalid;
    return;
  }
  const Candidate& c = d.candidates[chosen];
  Node& node = out.node;
  node = Node{};
  node.x = w.best.row(c.n).transpose();
  node.parent = out.near;
  node.edge.u = c.u;
  node.edge.substeps = c.n;
  out.nominal = nominalEdgeCost(o, c.u, c.n * problem_.model.params().dt);
  out.h = heuristic(node.x);
  out.tracked = false;
  if (near.cost + out.nominal + out.h >= c_best) {  // the bound at the batch start; apply() checks it again
    out.kind = Outcome::kBound;
    return;
  }
  if (!chanceHolds(near, w.best, node)) {  // before the ensemble: a branch that cannot meet the bound
    out.kind = Outcome::kChance;
    return;
  }
  out.tracked = finishEdge(node.edge, w);  // closed-loop ensemble under M, CVaR edge cost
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
  node.cost = near.cost + node.edge.cost;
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

void AoRrtPlanner::evaluateBatch(std::vector<Draw>& draws) {
  // the batch grows with the tree, up to options.batch: a small tree extends mostly from the same few nodes,
  // and a batch's iterations cannot extend each other's nodes (a function of the tree size: deterministic)
  const std::size_t batch = static_cast<std::size_t>(
      std::min<std::int64_t>(options_.batch, std::max<std::int64_t>(1, nodes_.size() / kNodesPerBatchSlot)));
  // 1. the batch's random numbers, in order; 2. every iteration against the tree as it stands, in parallel
  draws.resize(batch);
  for (auto& d : draws) d = draw();
  pending_.assign(batch, Outcome{});
  pending_next_ = 0;
  const double c_best = c_best_;
  pool_->parallelFor(static_cast<int>(batch),
                     [&](int i, int worker) { evaluate(draws[i], c_best, pending_[i], *workers_[worker]); });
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
    if (seconds(t_call, now) >= o.time_limit || static_cast<int>(nodes_.size()) >= o.max_nodes) break;
    if (should_stop && seconds(last_poll, now) > 0.01) {
      last_poll = now;
      if ((cancelled = should_stop())) break;
    }
    if (pending_next_ >= pending_.size()) evaluateBatch(draws);
    // 3. insert in order; what the iteration budget leaves of the batch waits for the next grow(), so that two
    // calls of N iterations build the tree one call of 2 N builds
    while (!done && pending_next_ < pending_.size() && !budget_spent()) {
      if (static_cast<int>(nodes_.size()) >= o.max_nodes) {
        done = true;
        break;
      }
      ++stats_.iterations;
      timings_.total_s = search_time();
      done = !apply(pending_[pending_next_++], now_s);  // the whole tree pruned: the bound is optimal within it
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

}  // namespace riskplan::planning
