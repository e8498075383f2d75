// Risk-aware AO-RRT (Hauser & Zhou 2016) in the state-cost space, with every
// edge tracked in closed loop under all of M and a CVaR edge cost (paper,
// "AO-RRT Implementation").
//
// Each iteration:
//  1. sample a state (the goal region with probability goal_bias) and, once a
//     solution exists, a cost bound c_s ~ U[0, c_best);
//  2. nearest node by d = d_X(x, x_s) + cost_weight * max(0, c - c_s), with
//     d_X^2 = dx^2 + dy^2 + (heading_weight wrap(dtheta))^2
//             + (velocity_weight dv)^2 + (yaw_rate_weight domega)^2
//     (Hauser's one-sided state-cost distance; an exact grid search over
//     position and heading, state_cost_nearest.hpp, needs no metric property);
//  3. extension: `extension_candidates` random controls, each held for a
//     random number of substeps in [min_substeps, max_substeps]; the valid
//     candidate whose nominal end state is nearest the sample is kept;
//  4. edge cost = effort (R_v v_cmd^2 + R_omega omega_cmd^2) T + time_weight T
//                 + risk_weight CVaR_alpha(violation over M)   (edgeCost, aorrt_options.hpp);
//  5. reject when c_parent + c_edge + h(x_new) >= c_best, with the admissible
//     cost-to-go h(x) = time_weight max(0, |p - p_goal| - tol) / (speed_bound_factor max|v_cmd|);
//     the nominal part is checked before the costly ensemble rollout;
//  6. a node in the goal region that beats c_best becomes the solution; nodes
//     with c + h >= c_best are then pruned from the search.
//
// Batches and threads. Iterations run in batches of up to `batch` (AoRrtOptions;
// a tree of N nodes takes batches of min(batch, max(1, N / 64)), so a young tree
// grows one iteration at a time, as a batch's iterations cannot extend each
// other's nodes): the batch's random numbers are drawn in order from one std::mt19937_64
// seeded with options.seed, then steps 2-5 of every iteration are computed
// against the tree as it stood before the batch, on `threads` threads (each
// with its own edge evaluator), and the results are inserted in order (the
// bound checks repeated against the current best cost). The plan is therefore
// a function of the seed and the batch size, never of the thread count or of
// the scheduling; batch = 1 is the sequential algorithm.
//
// Anytime and resumable: plan() starts afresh, grow() goes on from the tree,
// bound and random stream the last call left (and the rest of a batch an
// iteration budget cut short), so two grow() calls of N iterations build the
// tree one of 2 N builds.
//
// Replanning (the rover moves and sees more; the tree survives):
//  - advance(x, t): the committed prefix ends t seconds along the current best
//    path. If x is the path's own state there (at a knot or inside an edge),
//    the tree is re-rooted there: a knot becomes the root, or x becomes the
//    root joined to the next knot by the rest of that edge, and the subtree
//    hanging from it is kept; everything else is dropped. Otherwise x becomes
//    a new root alone and the rest of the old path is replayed from it
//    (seed()). Costs are re-based on the new root.
//  - updateObstacles(field): the kept edges are checked against the new
//    obstacles. An edge whose nominal reference now comes closer than the
//    clearance margin to an added obstacle is removed with its subtree. An
//    edge whose tracked ensemble may now feel an added or removed obstacle has
//    its CVaR recomputed. The invariant, tested: every kept node's cost is its
//    parent's cost plus its edge's cost on the current obstacles, exactly. An
//    edge is left alone only when its ensemble provably cannot feel a changed
//    obstacle: with the edge's reference inside a disc of radius `reach` and
//    every tracked rollout within `spread` of the reference (both stored when
//    the edge was built), a changed obstacle i whose clearance from the disc
//    exceeds spread + kappa(alpha) sigma_i keeps RiskSDF's violation where it
//    was (RiskSDF is 1-Lipschitz and the violation only sees F_i < 0).
//  - seed(controls, substeps): replay a control path from the root (the rest
//    of the previous solution, or a refined plan), re-checked on the current
//    map, as new nodes.
// The chance constraint (chance.hpp; chance_bound < 1): an extension whose
// path from the root has a nominal boundary risk P_nom above the bound is
// refused before its ensemble is tracked, so the search spends its
// iterations on routes that can meet the bound. P_nom is kept exact through
// replanning: from the new root after advance (the driven prefix no longer
// counts), and on the new obstacles after updateObstacles (a node that now
// breaks the bound goes, with its subtree).
// Each returns a ReplanReport (kept, dropped, re-checked, re-costed, seeded).
// After advance or updateObstacles, the states of the previous best path ahead
// of the new root are a waypoint cache (Bruce & Veloso's execution-extended
// RRT): a sample is one of them with probability waypoint_bias, so the search
// looks first where the last plan went; clear() and plan() empty it.
// A guide (setGuide: a route of positions, such as a grid route on the inflated
// map, planning/grid_route.py) joins the cache: its states, heading along the
// route at half the top speed, are drawn with the cache's probability, which
// threads the narrow passages random extensions rarely find. The guide stays
// until replaced; the plan is a function of the seed, the batch and the guide.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "riskplan/planning/aorrt_options.hpp"
#include "riskplan/planning/chance.hpp"
#include "riskplan/planning/edge_evaluator.hpp"
#include "riskplan/planning/problem.hpp"
#include "riskplan/planning/state_cost_nearest.hpp"
#include "riskplan/planning/thread_pool.hpp"
#include "riskplan/planning/tree_records.hpp"

namespace riskplan::planning {

enum class PlanStatus { kSolved, kNoSolution, kCancelled };
std::string toString(PlanStatus s);

struct CostTracePoint {
  double time_s;
  std::int64_t iteration;
  double cost;
};

/// How the tree grew: one point each time the node count reaches a multiple of 1000.
struct GrowthPoint {
  std::int64_t nodes;
  std::int64_t iterations;
  double time_s;  ///< search time since the tree was started (s)
};

struct Timings {
  double total_s = 0.0;            ///< wall time of the search
  double ensemble_s = 0.0;         ///< closed-loop tracking under M (summed over the threads)
  double reference_s = 0.0;        ///< nominal candidate rollouts + collision checks (summed over the threads)
  double nearest_s = 0.0;          ///< nearest-node queries (summed over the threads)
  double first_solution_s = -1.0;  ///< -1 when none
};

/// The plan. K edges; knots (K + 1, 5); dense nominal substeps with times.
struct AoRrtResult {
  PlanStatus status = PlanStatus::kNoSolution;
  bool has_solution = false;
  double cost = 0.0;                            ///< total edge cost of the path
  Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor> states;    ///< (K + 1, 5)
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> controls;  ///< (K, 2)
  Eigen::VectorXi substeps;                     ///< (K,) substeps per edge
  Eigen::VectorXd durations;                    ///< (K,) s
  Eigen::VectorXd edge_cvar;                    ///< (K,) CVaR of the violation (m s)
  Eigen::VectorXd edge_cost;                    ///< (K,)
  double nominal_risk = 0.0;                    ///< P_nom of the path (chance.hpp): its boundary risk, untracked
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> dense;     ///< (sum n + 1, 6): t, x, y, theta, v_x, omega
  std::vector<CostTracePoint> trace;            ///< best cost versus time (non-increasing between replans)
  std::vector<GrowthPoint> growth;              ///< tree size versus iterations and time
  TreeStats stats;
  Timings timings;
  int threads = 1;                              ///< threads the search ran on
};

class AoRrtPlanner {
 public:
  /// The planner keeps its own copy of `problem` (updateObstacles and advance change it).
  AoRrtPlanner(const PlanningProblem& problem, AoRrtOptions options);
  ~AoRrtPlanner();

  /// Plan from scratch until a budget is spent. `should_stop` (optional) is
  /// polled about every 10 ms; when it returns true the planner returns what
  /// it has with status kCancelled.
  AoRrtResult plan(const std::function<bool()>& should_stop = {});
  /// Go on from the current tree (or start one) with a fresh budget:
  /// options().time_limit seconds and options().max_iterations more
  /// iterations. Times, statistics and the trace accumulate across calls.
  AoRrtResult grow(const std::function<bool()>& should_stop = {});
  /// The tree's current best plan, without searching.
  AoRrtResult result() const;
  /// Forget the tree: the next grow() starts from the seed again.
  void clear();
  /// A guiding route of positions (P, 2) m (header comment); an empty one removes it.
  void setGuide(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& xy);
  std::size_t guideSize() const { return guide_.size(); }

  /// The committed prefix ends `time_s` seconds along the best path, at state x (header comment).
  ReplanReport advance(const State& x, double time_s);
  /// New obstacles for the kept tree (header comment); the rover, workspace and goal are unchanged.
  ReplanReport updateObstacles(const risk::ObstacleField& field) { return updateMap(field, problem_.unknown); }
  /// New obstacles and new unknown space (PlanningProblem::unknown): as updateObstacles, and every kept edge a
  /// changed unknown region may reach (its reference's bounding disc) has its metres in unknown space, and so its
  /// price, recomputed: the costs stay exact down the tree.
  ReplanReport updateMap(const risk::ObstacleField& field, std::shared_ptr<const UnknownSpace> unknown);
  /// Replay `controls` (K, 2) with `substeps` (K,) from the root as new nodes, up to the first invalid edge.
  ReplanReport seed(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& controls,
                    const Eigen::Ref<const Eigen::VectorXi>& substeps);

  /// The tree: (nodes, 6) rows [x, y, theta, v_x, omega, cost] and parent indices (-1 root).
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> treeNodes() const;
  Eigen::VectorXi treeParents() const;
  /// Each node's edge from its parent: (nodes, 2) controls, (nodes,) substeps and edge costs (the root's are 0).
  Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> treeControls() const;
  Eigen::VectorXi treeSubsteps() const;
  Eigen::VectorXd treeEdgeCosts() const;

  const AoRrtOptions& options() const { return options_; }
  const PlanningProblem& problem() const { return problem_; }
  int threads() const;
  /// Change options between calls (validated). The seed takes effect at the next clear().
  void setOptions(const AoRrtOptions& options);

 private:
  /// A node's edge from its parent: the held command and its substeps, and what tracking it under M found.
  /// One value, so that re-attaching an edge (advance) or re-costing it (updateObstacles) copies all of it: a
  /// field added here cannot be dropped by a copy.
  struct Edge {
    Control u = Control::Zero();
    int substeps = 0;
    double cvar = 0.0;    ///< CVaR_alpha of the tracked ensemble (m s)
    double cost = 0.0;    ///< edgeCost
    double unknown_m = 0.0;  ///< m of the reference in unknown space (unknown_space.hpp), priced in cost
    double spread = 0.0;  ///< m: how far any tracked rollout strays from the reference (0 untracked)
    Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< the reference's bounding disc: centre (m) ...
    double reach = 0.0;                                ///< ... and radius (m)
    std::vector<NearClearance> near{};  ///< the edge's obstacles within kNearSigmas (chance constraint)
  };
  struct Node {
    State x = State::Zero();
    double cost = 0.0;
    int parent = -1;
    Edge edge{};
    bool pruned = false;
    std::vector<NearClearance> path_near{};  ///< the path's from the root: edge.near merged down the tree
    double chance = 0.0;                     ///< P_nom of the path from the root
    /// A root at x: no edge, its bounding disc the point x.
    static Node root(const State& x);
  };
  struct Candidate {
    Control u;
    int n;
  };
  /// One iteration's random numbers, drawn in order.
  struct Draw {
    State xs;
    double cs = 0.0;
    bool bounded = false;
    std::vector<Candidate> candidates;
  };
  /// One iteration computed against the tree at the batch start.
  struct Outcome {
    enum Kind { kNoNode, kInvalid, kBound, kChance, kReady } kind = kNoNode;
    int near = -1;
    Node node{};
    double nominal = 0.0;
    double h = 0.0;
    bool tracked = false;
  };
  /// Where a time along the best path falls (advance): on a knot, or substep `step` inside the edge into
  /// `edge`; and the rest of the path after it, as a control path and as the next waypoint cache.
  struct ChainCut {
    int knot = -1;
    int edge = -1;
    int step = 0;
    std::vector<std::pair<Control, int>> rest;  ///< the edges after the cut, the one it falls in cut short
    std::vector<State> ahead;                   ///< the knots after the cut
  };
  struct Worker;

  // search (aorrt.cpp)
  double heuristic(const State& x) const;
  void start();
  void rebuildEvaluators();
  Draw draw();
  void evaluate(const Draw& d, double c_best, Outcome& out, Worker& w) const;
  /// The best of a draw's candidate extensions from `near` (nominal rollouts only, its reference left in
  /// w.best); -1 when every candidate is invalid.
  int chooseCandidate(const Draw& d, const Node& near, Worker& w) const;
  /// Insert one outcome in order; false when the whole tree is pruned (no node to extend).
  bool apply(const Outcome& out, const std::function<double()>& now_s);
  /// One batch: its draws, evaluated in parallel against the tree as it stands, into pending_.
  void evaluateBatch(std::vector<Draw>& draws);
  /// The node an edge (u, n) from `parent` makes, tracked under M; false when the reference is invalid or the
  /// path breaks the chance constraint.
  bool makeNode(int parent, const State& from, const Control& u, int n, Worker& w, Node& out) const;
  /// The edge's ensemble under M (when risk-aware), its cost and its bounding disc, from the reference in w.best.
  /// True when it tracked an ensemble.
  bool finishEdge(Edge& edge, Worker& w) const;
  /// The chance constraint on `node`, an edge from `parent` whose reference is `ref`: its near lists and P_nom
  /// set; false when P_nom exceeds the bound.
  bool chanceHolds(const Node& parent, const Trajectory& ref, Node& node) const;
  bool chanceOn() const { return options_.chance_bound < 1.0; }
  /// Every node's path_near and chance again from the edges down (after the root or the obstacles changed).
  void refreshChance();
  void acceptSolution(int index, double cost, double t_s);
  void insertNode(const Node& node);
  void pruneAbove(double c_best);
  StateCostNearest emptyIndex() const;

  // replanning (aorrt_replan.cpp)
  /// Keep the nodes flagged in `keep` (parents before children), renumbered in order; re-rooting costs,
  /// best solution, pruning and the nearest-neighbour index are rebuilt.
  void compact(const std::vector<char>& keep, double cost_offset);
  void refreshBest();
  ChainCut cutBestChain(double time_s) const;
  /// The state at a cut: its knot's, or the nominal reference's after `step` substeps of its edge.
  State cutState(const ChainCut& cut) const;
  void rerootAtKnot(int knot, const State& x);
  /// x inside the edge into `edge`, `step` substeps along: x becomes the root, joined to the edge's end by the
  /// rest of the edge; false when the rest does not reach the edge's end exactly.
  bool rerootInsideEdge(int edge, int step, const State& x);
  /// A new root at x alone (the random stream, statistics, timings and traces go on), then `rest` replayed from
  /// it; the nodes seeded.
  std::int64_t restartWithReplay(const State& x, const std::vector<std::pair<Control, int>>& rest);
  /// What a changed field means for one kept edge (updateObstacles).
  struct EdgeRecheck {
    bool recheck = false;  ///< an added obstacle may reach the nominal reference's hard-check margin
    bool recost = false;   ///< a changed obstacle may change the ensemble's CVaR
    bool rechance = false; ///< an added obstacle may change the path's P_nom
    bool reprice = false;  ///< a changed unknown region may reach the reference: its metres in it again
  };
  EdgeRecheck recheckOf(const Node& nd, const Node& parent, const std::vector<risk::Obstacle>& added,
                        const std::vector<risk::Obstacle>& removed, Worker& w) const;
  /// Whether a changed unknown region (indices into old regions, then new: UnknownSpace::changedIn) may reach
  /// the edge's reference disc.
  bool mayMeetChanged(const Node& nd, const UnknownSpace& before, const std::vector<std::size_t>& changed) const;
  /// One kept edge on the new field: re-tracked and re-costed as `what` says, its path's P_nom again; false
  /// when it goes (it meets an obstacle, or its path breaks the bound).
  bool refreshEdge(Node& nd, const Node& parent, const EdgeRecheck& what, const std::vector<int>& to_new,
                   ReplanReport& report, Worker& w);
  /// The report's solution fields and time, from the tree as it now stands.
  void closeReport(ReplanReport& report, std::chrono::steady_clock::time_point t0) const;

  // views (aorrt_views.cpp)
  /// The node indices from the root to `node`, in order: the one chain walk.
  std::vector<int> chainTo(int node) const;
  std::vector<int> bestChain() const { return chainTo(best_node_); }
  AoRrtResult snapshot(bool cancelled) const;
  void extractPath(int goal_node, AoRrtResult& out) const;

  PlanningProblem problem_;
  AoRrtOptions options_;
  double margin_ = 0.0;  // the hard check's clearance, holdable from the current root
  // the search, kept across grow() calls
  bool started_ = false;
  std::mt19937_64 rng_;
  std::vector<Node> nodes_;
  StateCostNearest index_;
  std::unique_ptr<ThreadPool> pool_;
  std::vector<std::unique_ptr<Worker>> workers_;
  std::vector<State> waypoints_;  // the previous best path's states ahead of the root (advance, updateObstacles)
  std::vector<State> guide_;      // a guiding route's states (setGuide), drawn with the waypoints
  std::vector<Outcome> pending_;  // the rest of a batch an iteration budget cut short, applied by the next grow()
  std::size_t pending_next_ = 0;
  double c_best_ = 0.0;
  int best_node_ = -1;
  TreeStats stats_;
  Timings timings_;
  std::vector<CostTracePoint> trace_;
  std::vector<GrowthPoint> growth_;
};

}  // namespace riskplan::planning
