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
//                 + risk_weight CVaR_alpha(violation over M)   (edge_evaluator.hpp);
//  5. reject when c_parent + c_edge + h(x_new) >= c_best, with the admissible
//     cost-to-go h(x) = time_weight max(0, |p - p_goal| - tol) / (speed_bound_factor max|v_cmd|);
//     the nominal part is checked before the costly ensemble rollout;
//  6. a node in the goal region that beats c_best becomes the solution; nodes
//     with c + h >= c_best are then pruned from the search.
// All randomness comes from one std::mt19937_64 seeded with options.seed.
// The search is anytime and resumable: plan() starts afresh, grow() goes on
// from the tree, bound and random stream the last call left, so two grow()
// calls of N iterations build the same tree as one plan() of 2 N.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "riskplan/planning/aorrt_options.hpp"
#include "riskplan/planning/edge_evaluator.hpp"
#include "riskplan/planning/problem.hpp"
#include "riskplan/planning/state_cost_nearest.hpp"

namespace riskplan::planning {

enum class PlanStatus { kSolved, kNoSolution, kCancelled };
std::string toString(PlanStatus s);

struct CostTracePoint {
  double time_s;
  std::int64_t iteration;
  double cost;
};

struct TreeStats {
  std::int64_t iterations = 0;
  std::int64_t nodes = 0;
  std::int64_t invalid_extensions = 0;   ///< every candidate hit an obstacle or the workspace bound
  std::int64_t bound_rejections = 0;     ///< rejected by c + h >= c_best
  std::int64_t pruned_nodes = 0;         ///< excluded from the search after the bound tightened
  std::int64_t ensemble_rollouts = 0;    ///< edges tracked under all of M
  std::int64_t solutions = 0;            ///< times the best cost improved
};

/// How the tree grew: one point each time the node count reaches a multiple of 1000.
struct GrowthPoint {
  std::int64_t nodes;
  std::int64_t iterations;
  double time_s;  ///< search time since the tree was started (s)
};

struct Timings {
  double total_s = 0.0;
  double ensemble_s = 0.0;       ///< closed-loop tracking under M
  double reference_s = 0.0;      ///< nominal candidate rollouts + collision checks
  double nearest_s = 0.0;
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
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> dense;     ///< (sum n + 1, 6): t, x, y, theta, v_x, omega
  std::vector<CostTracePoint> trace;            ///< best cost versus time (non-increasing)
  std::vector<GrowthPoint> growth;              ///< tree size versus iterations and time
  TreeStats stats;
  Timings timings;
};

class AoRrtPlanner {
 public:
  AoRrtPlanner(const PlanningProblem& problem, AoRrtOptions options);

  /// Plan from scratch until a budget is spent. `should_stop` (optional) is
  /// polled about every 10 ms; when it returns true the planner returns what
  /// it has with status kCancelled.
  AoRrtResult plan(const std::function<bool()>& should_stop = {});
  /// Go on from the current tree (or start one) with a fresh budget:
  /// options().time_limit seconds and options().max_iterations more
  /// iterations. Times, statistics and the trace accumulate across calls.
  AoRrtResult grow(const std::function<bool()>& should_stop = {});
  /// Forget the tree: the next grow() starts from the seed again.
  void clear();

  /// The tree after plan(): (nodes, 6) rows [x, y, theta, v_x, omega, cost] and parent indices (-1 root).
  Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> treeNodes() const;
  Eigen::VectorXi treeParents() const;

  const AoRrtOptions& options() const { return options_; }
  /// Change options between calls (validated). The seed takes effect at the next clear().
  void setOptions(const AoRrtOptions& options);

 private:
  struct Node {
    State x;
    double cost;
    int parent;
    Control u;
    int substeps;
    double edge_cvar;
    double edge_cost;
    bool pruned;
  };
  /// One extension: the kept candidate's control, substeps and nominal rollout.
  struct Extension {
    Control u = Control::Zero();
    int substeps = 0;
  };

  double heuristic(const State& x) const;
  void start();
  State sampleState(double* cost_bound);
  Extension bestCandidate(const State& x_near, const State& sample);
  /// One iteration: sample, nearest, best candidate, cost-bound checks, closed-loop ensemble, insert, goal
  /// check. `now_s` gives the search time for the trace. False when the whole tree is pruned (the bound is
  /// optimal within the tree).
  bool iterate(const std::function<double()>& now_s);
  /// A solution reached at node `index` with cost `cost`: record it and prune the tree above it.
  void acceptSolution(int index, double cost, double t_s);
  void insertNode(const Node& node);
  void pruneAbove(double c_best);
  AoRrtResult snapshot(bool cancelled) const;
  void extractPath(int goal_node, AoRrtResult& out) const;

  const PlanningProblem& problem_;
  AoRrtOptions options_;
  // the search, kept across grow() calls
  bool started_ = false;
  std::mt19937_64 rng_;
  std::vector<Node> nodes_;
  StateCostNearest index_;
  std::unique_ptr<EdgeEvaluator> evaluator_;
  EnsembleResult ensemble_;
  Trajectory candidate_, best_candidate_;
  double c_best_ = 0.0;
  int best_node_ = -1;
  TreeStats stats_;
  Timings timings_;
  std::vector<CostTracePoint> trace_;
  std::vector<GrowthPoint> growth_;
};

}  // namespace riskplan::planning
