// What AO-RRT reports of its tree: the running statistics (TreeStats) and
// what one replanning operation did (ReplanReport). Each is declared from
// one field list, X(type, name, default, description), which also writes
// its JSON (toJson, the service's answers) and its Python dict (the
// binding, cpp/bindings/planning_py.cpp): a field added to a list reaches
// every reader, and none is dropped by a hand-written copy.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>

namespace riskplan::planning {

// clang-format off
#define RISKPLAN_TREE_STATS_FIELDS(X)                                                                       \
  X(std::int64_t, iterations, 0, "iterations run")                                                          \
  X(std::int64_t, nodes, 0, "nodes in the tree")                                                            \
  X(std::int64_t, invalid_extensions, 0, "every candidate hit an obstacle or the workspace bound")         \
  X(std::int64_t, bound_rejections, 0, "rejected by c + h >= c_best")                                       \
  X(std::int64_t, pruned_nodes, 0, "excluded from the search after the bound tightened")                   \
  X(std::int64_t, ensemble_rollouts, 0, "edges tracked under all of M")                                     \
  X(std::int64_t, solutions, 0, "times the best cost improved")                                             \
  X(std::int64_t, kept_nodes, 0, "replanning: nodes the last advance kept")                                 \
  X(std::int64_t, dropped_nodes, 0, "replanning: nodes advance and updateObstacles removed")                \
  X(std::int64_t, rechecked_edges, 0, "replanning: kept edges re-simulated against new obstacles")          \
  X(std::int64_t, recosted_edges, 0, "replanning: kept edges whose CVaR was recomputed")                    \
  X(std::int64_t, repriced_edges, 0, "replanning: kept edges whose metres in unknown space were recomputed")  \
  X(std::int64_t, seeded_nodes, 0, "replanning: nodes inserted by replaying a path")                        \
  X(std::int64_t, chance_pruned, 0, "extensions and kept nodes refused by the chance constraint")

#define RISKPLAN_REPLAN_REPORT_FIELDS(X)                                                                    \
  X(std::int64_t, kept, 0, "nodes kept")                                                                    \
  X(std::int64_t, dropped, 0, "nodes removed (off the new root's subtree, or their edge now collides)")     \
  X(std::int64_t, rechecked, 0, "edges re-simulated against the new obstacles")                             \
  X(std::int64_t, recosted, 0, "edges whose CVaR was recomputed")                                           \
  X(std::int64_t, repriced, 0, "edges whose metres in unknown space were recomputed (a changed region near)")  \
  X(std::int64_t, seeded, 0, "nodes inserted by replaying a path")                                          \
  X(bool, reconnected, false, "advance: x lay on the path, the tree was re-rooted there")                   \
  X(bool, has_solution, false, "a solution survives (its cost re-based)")                                   \
  X(double, cost, 0.0, "its cost")                                                                          \
  X(double, time_s, 0.0, "wall time of the operation (s)")
// clang-format on

#define RISKPLAN_DECLARE_RECORD_FIELD_(type, name, value, doc) type name{value};

/// The tree's statistics since it was started (RISKPLAN_TREE_STATS_FIELDS).
struct TreeStats {
  RISKPLAN_TREE_STATS_FIELDS(RISKPLAN_DECLARE_RECORD_FIELD_)
};

/// What one advance, updateObstacles or seed did (RISKPLAN_REPLAN_REPORT_FIELDS).
struct ReplanReport {
  RISKPLAN_REPLAN_REPORT_FIELDS(RISKPLAN_DECLARE_RECORD_FIELD_)
};

#undef RISKPLAN_DECLARE_RECORD_FIELD_

/// Every field by name.
nlohmann::json toJson(const TreeStats& s);
nlohmann::json toJson(const ReplanReport& r);

}  // namespace riskplan::planning
