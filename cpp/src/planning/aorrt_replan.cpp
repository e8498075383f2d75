// AO-RRT's replanning: the kept tree advanced to a new root, updated with new obstacles, seeded with a control
// path, and compacted (planning/aorrt.hpp says what each keeps exact).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "aorrt_worker.hpp"
#include "riskplan/planning/aorrt.hpp"
#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::planning {
namespace {

using namespace aorrt_detail;  // Clock, seconds, kInf

bool sameObstacle(const risk::Obstacle& a, const risk::Obstacle& b) {
  return a.sigma == b.sigma && geometry::sameShape(a.shape, b.shape);
}

/// The obstacles of `from` that `to` does not hold (exact comparison of shape and sigma).
std::vector<risk::Obstacle> missingFrom(const std::vector<risk::Obstacle>& from, const std::vector<risk::Obstacle>& to) {
  std::vector<risk::Obstacle> out;
  for (const auto& o : from)
    if (std::none_of(to.begin(), to.end(), [&](const risk::Obstacle& p) { return sameObstacle(o, p); }))
      out.push_back(o);
  return out;
}

/// Each obstacle of `from`'s index in `to` when `to` holds it unchanged, else -1.
std::vector<int> renumbering(const std::vector<risk::Obstacle>& from, const std::vector<risk::Obstacle>& to) {
  std::vector<int> out(from.size(), -1);
  for (std::size_t i = 0; i < from.size(); ++i)
    for (std::size_t j = 0; j < to.size(); ++j)
      if (sameObstacle(from[i], to[j])) {
        out[i] = static_cast<int>(j);
        break;
      }
  return out;
}

}  // namespace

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
  index_ = emptyIndex();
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

void AoRrtPlanner::closeReport(ReplanReport& report, Clock::time_point t0) const {
  report.has_solution = best_node_ >= 0;
  report.cost = report.has_solution ? c_best_ : 0.0;
  report.time_s = seconds(t0, Clock::now());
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
    node.cost = nodes_[parent].cost + node.edge.cost;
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
  closeReport(report, t0);
  return report;
}

// ---- advance ---------------------------------------------------------------------------------------------------

AoRrtPlanner::ChainCut AoRrtPlanner::cutBestChain(double time_s) const {
  ChainCut cut;
  const std::vector<int> chain = started_ ? bestChain() : std::vector<int>{};
  if (chain.size() < 2) return cut;
  const double dt = problem_.model.params().dt;
  cut.knot = chain.back();
  bool found = false;
  double t = 0.0;  // the time at which the edge into chain[k + 1] starts
  for (std::size_t k = 0; k + 1 < chain.size(); ++k) {
    const Node& child = nodes_[chain[k + 1]];
    const int n = child.edge.substeps;
    const int step = static_cast<int>(std::lround((time_s - t) / dt));
    if (!found && step <= 0) {
      cut.knot = chain[k];
      found = true;
    } else if (!found && step < n) {
      cut.knot = -1;
      cut.edge = chain[k + 1];
      cut.step = step;
      found = true;
    }
    const double end = t + n * dt;
    if (end > time_s + 0.5 * dt) {  // the rest of the path: the edges that end after the cut
      const int done_steps = std::max(0, static_cast<int>(std::lround((time_s - t) / dt)));
      cut.rest.emplace_back(child.edge.u, n - std::min(done_steps, n - 1));
      cut.ahead.push_back(child.x);
    }
    t = end;
  }
  return cut;
}

State AoRrtPlanner::cutState(const ChainCut& cut) const {
  if (cut.knot >= 0) return nodes_[cut.knot].x;
  Trajectory ref;
  const Node& nd = nodes_[cut.edge];
  workers_[0]->evaluator.reference(nodes_[nd.parent].x, nd.edge.u, cut.step, ref);
  return ref.row(ref.rows() - 1).transpose();
}

void AoRrtPlanner::rerootAtKnot(int knot, const State& x) {
  // the knot becomes the root; its subtree stays
  std::vector<char> keep(nodes_.size(), 0);
  keep[knot] = 1;
  for (std::size_t i = knot + 1; i < nodes_.size(); ++i) keep[i] = nodes_[i].parent >= 0 && keep[nodes_[i].parent];
  const double offset = nodes_[knot].cost;
  nodes_[knot].parent = -1;
  nodes_[knot].x = x;
  compact(keep, offset);
  nodes_[0].edge = Edge{};  // a root has no edge (its bounding disc as it was: only edges' discs are read)
  nodes_[0].edge.center = nodes_[0].x.head<2>();
}

bool AoRrtPlanner::rerootInsideEdge(int edge, int step, const State& x) {
  Node& child = nodes_[edge];
  Node joined;
  rebuildEvaluators();  // the margin holdable from the new root
  if (!makeNode(0, x, child.edge.u, child.edge.substeps - step, *workers_[0], joined) ||
      (joined.x - child.x).cwiseAbs().maxCoeff() > 1e-9)
    return false;
  std::vector<char> keep(nodes_.size(), 0);
  keep[edge] = 1;
  for (std::size_t i = edge + 1; i < nodes_.size(); ++i) keep[i] = nodes_[i].parent >= 0 && keep[nodes_[i].parent];
  const double offset = child.cost - joined.edge.cost;  // the child's new cost is the joined edge's
  child.parent = -1;
  child.edge = joined.edge;  // the whole edge value: the rest of the edge, tracked from x
  if (options_.risk_weight > 0.0) ++stats_.ensemble_rollouts;
  compact(keep, offset);
  // the root goes in front; every kept index moves up by one
  for (auto& nd : nodes_) nd.parent = nd.parent >= 0 ? nd.parent + 1 : 0;
  nodes_.insert(nodes_.begin(), Node::root(x));
  compact(std::vector<char>(nodes_.size(), 1), 0.0);
  return true;
}

std::int64_t AoRrtPlanner::restartWithReplay(const State& x, const std::vector<std::pair<Control, int>>& rest) {
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> u(static_cast<Eigen::Index>(rest.size()), 2);
  Eigen::VectorXi n(static_cast<Eigen::Index>(rest.size()));
  for (std::size_t k = 0; k < rest.size(); ++k) {
    u.row(k) = rest[k].first.transpose();
    n[k] = rest[k].second;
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
  insertNode(Node::root(x));
  return u.rows() > 0 ? seed(u, n).seeded : 0;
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
  const ChainCut cut = cutBestChain(time_s);  // where the committed prefix ends on the best path
  const bool has_path = cut.knot >= 0 || cut.edge >= 0;
  const bool on = has_path && (x - cutState(cut)).cwiseAbs().maxCoeff() <= 1e-9;
  problem_.start = x;
  if (on && cut.knot >= 0) {
    rerootAtKnot(cut.knot, x);
    report.reconnected = true;
  } else if (on) {
    report.reconnected = rerootInsideEdge(cut.edge, cut.step, x);
  }
  if (!report.reconnected)  // x is off the path (or no path yet): a new root, the rest of the path replayed
    report.seeded = restartWithReplay(x, cut.rest);
  else
    rebuildEvaluators();
  if (!cut.ahead.empty()) waypoints_ = cut.ahead;
  report.kept = static_cast<std::int64_t>(nodes_.size()) - report.seeded;
  report.dropped = std::max<std::int64_t>(0, before - report.kept);
  stats_.kept_nodes = report.kept;
  stats_.dropped_nodes += report.dropped;
  closeReport(report, t0);
  return report;
}

// ---- updateObstacles -------------------------------------------------------------------------------------------

AoRrtPlanner::EdgeRecheck AoRrtPlanner::recheckOf(const Node& nd, const Node& parent,
                                                  const std::vector<risk::Obstacle>& added,
                                                  const std::vector<risk::Obstacle>& removed, Worker& w) const {
  const double kappa = risk::cvarKappa(options_.alpha);
  const double r = problem_.field->robotRadius();
  const bool risk_aware = options_.risk_weight > 0.0;
  // a changed obstacle's rover-disc clearance from the edge's reference disc (a lower bound along the reference)
  auto clearance = [&](const risk::Obstacle& o) {
    return geometry::signedDistance(o.shape, nd.edge.center) - nd.edge.reach - r;
  };
  EdgeRecheck what;
  // the changed obstacles the edge's ensemble may feel: within spread + kappa sigma of its reference disc.
  // A removal only lowers a CVaR, so an edge at CVaR 0 cannot feel one.
  std::vector<const risk::Obstacle*> feel;
  for (const auto& o : added) {
    const double c = clearance(o);
    what.recheck = what.recheck || c < margin_ + 1e-9;
    if (risk_aware && c - nd.edge.spread - kappa * o.sigma < 1e-9) feel.push_back(&o);
    what.rechance = what.rechance || (chanceOn() && c < kNearSigmas * o.sigma);
  }
  if (nd.edge.cvar > 0.0)
    for (const auto& o : removed)
      if (risk_aware && clearance(o) - nd.edge.spread - kappa * o.sigma < 1e-9) feel.push_back(&o);
  if (!feel.empty() && !what.recheck && !what.rechance) {
    // the finer test on the reference's substeps (every tracked rollout stays within spread of its substep):
    // a nominal rollout instead of M tracked ones
    if (!w.evaluator.reference(parent.x, nd.edge.u, nd.edge.substeps, w.candidate)) {
      what.recheck = true;
    } else {
      for (const risk::Obstacle* o : feel) {
        double c = kInf;
        for (Eigen::Index k = 0; k < w.candidate.rows(); ++k)
          c = std::min(c, geometry::signedDistance(o->shape, w.candidate.row(k).head<2>().transpose()) - r);
        what.recost = what.recost || c - nd.edge.spread - kappa * o->sigma < 1e-9;
      }
    }
  }
  what.recost = what.recost || ((what.recheck || what.rechance) && !feel.empty());
  return what;
}

bool AoRrtPlanner::refreshEdge(Node& nd, const Node& parent, const EdgeRecheck& what, const std::vector<int>& to_new,
                               ReplanReport& report, Worker& w) {
  if (chanceOn()) {  // the edge's near obstacles in the new field's numbering; removed ones go
    std::vector<NearClearance> mapped;
    for (const auto& n : nd.edge.near)
      if (to_new[n.obstacle] >= 0) mapped.push_back({to_new[n.obstacle], n.clearance});
    std::sort(mapped.begin(), mapped.end(), [](const auto& a, const auto& b) { return a.obstacle < b.obstacle; });
    nd.edge.near = std::move(mapped);
  }
  double unknown_m = nd.edge.unknown_m;
  if (what.recheck || what.recost || what.rechance) {
    Node fresh;
    ++report.rechecked;
    // the edge now meets an obstacle, or its path the bound: it goes, with its subtree
    if (!makeNode(nd.parent, parent.x, nd.edge.u, nd.edge.substeps, w, fresh)) return false;
    nd.edge.near = fresh.edge.near;
    unknown_m = fresh.edge.unknown_m;
    if (what.recost) {
      ++report.recosted;
      if (options_.risk_weight > 0.0) ++stats_.ensemble_rollouts;
      nd.edge.cvar = fresh.edge.cvar;
      nd.edge.spread = fresh.edge.spread;
    }
  } else if (what.reprice) {  // a nominal rollout: the reference's metres in the new unknown space
    w.evaluator.reference(parent.x, nd.edge.u, nd.edge.substeps, w.candidate);
    unknown_m = problem_.unknown->lengthInside(w.candidate);
  }
  if (what.reprice) ++report.repriced;
  nd.edge.unknown_m = unknown_m;
  nd.edge.cost = edgeCost(options_, nd.edge.u, nd.edge.substeps * problem_.model.params().dt, nd.edge.cvar,
                          nd.edge.unknown_m);
  nd.cost = parent.cost + nd.edge.cost;  // parents come first: the costs are honest down the tree
  if (chanceOn()) {
    nd.path_near = mergeNear(parent.path_near, nd.edge.near);
    nd.chance = nominalRisk(*problem_.field, nd.path_near);
    if (nd.chance > options_.chance_bound) {  // a new obstacle put the path over the bound
      ++stats_.chance_pruned;
      return false;
    }
  }
  return true;
}

bool AoRrtPlanner::mayMeetChanged(const Node& nd, const UnknownSpace& before,
                                  const std::vector<std::size_t>& changed) const {
  const std::size_t n_before = before.regions().size();
  for (std::size_t k : changed) {
    const UnknownSpace& space = k < n_before ? before : *problem_.unknown;
    if (space.mayMeet(k < n_before ? k : k - n_before, nd.edge.center, nd.edge.reach)) return true;
  }
  return false;
}

ReplanReport AoRrtPlanner::updateMap(const risk::ObstacleField& field, std::shared_ptr<const UnknownSpace> unknown) {
  const auto t0 = Clock::now();
  if (field.robotRadius() != problem_.field->robotRadius())
    throw std::invalid_argument("updateObstacles: the rover radius must stay " +
                                std::to_string(problem_.field->robotRadius()) + " m, got " +
                                std::to_string(field.robotRadius()));
  if (!unknown) throw std::invalid_argument("updateMap: the unknown space must not be null (an empty one: no unknown)");
  if (!unknown->empty() && unknown->robotRadius() != field.robotRadius())
    throw std::invalid_argument("updateMap: the unknown space's rover radius (" +
                                std::to_string(unknown->robotRadius()) + " m) must be the field's (" +
                                std::to_string(field.robotRadius()) + " m)");
  ReplanReport report;
  const auto& old_obstacles = problem_.field->obstacles();
  const std::vector<risk::Obstacle> added = missingFrom(field.obstacles(), old_obstacles);
  const std::vector<risk::Obstacle> removed = missingFrom(old_obstacles, field.obstacles());
  const std::vector<int> to_new = renumbering(old_obstacles, field.obstacles());
  const std::shared_ptr<const UnknownSpace> before = problem_.unknown;
  const std::vector<std::size_t> changed = before->changedIn(*unknown);
  problem_.field = std::make_shared<const risk::ObstacleField>(field);
  problem_.checker = std::make_shared<const collision::FootprintChecker>(*problem_.field, problem_.workspace);
  problem_.unknown = std::move(unknown);
  rebuildEvaluators();  // they hold the problem's field; the margin holdable from the root may change too
  if (!started_ || (added.empty() && removed.empty() && changed.empty())) {
    report.kept = static_cast<std::int64_t>(nodes_.size());
    closeReport(report, t0);
    return report;
  }
  if (best_node_ >= 0) {  // the path before the change: the waypoint cache of the search that follows
    waypoints_.clear();
    for (int i : bestChain()) if (i != 0) waypoints_.push_back(nodes_[i].x);
  }
  const bool priced = !changed.empty();  // even at price 0: unknown_m stays exact for a later price
  std::vector<char> alive(nodes_.size(), 1);
  Worker& w = *workers_[0];
  for (std::size_t i = 1; i < nodes_.size(); ++i) {
    Node& nd = nodes_[i];
    const Node& parent = nodes_[nd.parent];
    EdgeRecheck what = recheckOf(nd, parent, added, removed, w);
    what.reprice = priced && mayMeetChanged(nd, *before, changed);
    alive[i] = alive[nd.parent] && refreshEdge(nd, parent, what, to_new, report, w);
  }
  const std::int64_t before_n = static_cast<std::int64_t>(nodes_.size());
  compact(alive, 0.0);
  report.kept = static_cast<std::int64_t>(nodes_.size());
  report.dropped = before_n - report.kept;
  stats_.dropped_nodes += report.dropped;
  stats_.rechecked_edges += report.rechecked;
  stats_.recosted_edges += report.recosted;
  stats_.repriced_edges += report.repriced;
  closeReport(report, t0);
  if (report.has_solution) trace_.push_back({timings_.total_s, stats_.iterations, c_best_});
  return report;
}

}  // namespace riskplan::planning
