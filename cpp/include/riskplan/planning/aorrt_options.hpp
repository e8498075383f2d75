// Options of the risk-aware AO-RRT planner: one field list, from which the
// struct, its validation, JSON reading and the Python keyword constructor,
// properties and __repr__ are generated.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "riskplan/planning/control_options.hpp"
#include "riskplan/planning/problem.hpp"

namespace riskplan::planning {

// X(type, name, default, domain, unit, description); domains in the notation of base/option_domain.hpp, checked by
// validate(): beyond them a value is a mistake (or would exhaust memory), not a plan. The gains and effort
// weights are the nested ControlOptions (control_options.hpp), their one definition.
/// The largest time_limit the table admits (s): what a caller with its own termination condition sets
/// (the OMPL bridge); tests/cpp/test_planning.cpp holds it equal to the table's bound.
inline constexpr double kMaxTimeLimit = 1e6;

#define RISKPLAN_AORRT_OPTIONS_FIELDS(X)                                                                         \
  X(double, time_limit, 1.0, "(0, 1e6]", "s", "wall-clock budget; planning stops at the first iteration past it") \
  X(std::int64_t, max_iterations, 0, "[0, 1e12]", "-",                                                          \
    "iteration budget; 0 = no limit (then time_limit decides)")                                                 \
  X(std::uint64_t, seed, 1, "[0, inf)", "-", "seed of the planner's own random generator (no global state)")    \
  X(double, risk_weight, 100.0, "[0, inf)", "1/(m s)",                                                          \
    "w_risk: weight of the edge CVaR in the edge cost; 0 = risk-neutral (default chosen on 23 maps, checked on 20 "  \
    "held-out ones: docs/aorrt.md)")                                                                             \
  X(double, alpha, 0.01, "(0, 1)", "-", "CVaR tail probability, for both the edge CVaR over M and RiskSDF's kappa(alpha)") \
  X(ControlOptions, control, ControlOptions{}, "", "-",                                                         \
    "Kanayama gains and effort weights of the tracked edges and the effort cost (ControlOptions)")              \
  X(double, time_weight, 0.2, "[0, inf)", "1/s", "cost per second of travel (keeps the planner from crawling)") \
  X(double, unknown_cost_per_m, 0.1, "[0, inf)", "1/m",                                                     \
    "cost per metre of nominal reference along which the rover disc overlaps unknown space (PlanningProblem::" \
    "unknown, unknown_space.hpp): the expected cost of finding rock there; the drive sets it from its prior of " \
    "rock cover (riskplan.driving.options); never counted as risk")                                           \
  X(int, min_substeps, 5, "[1, 1000]", "-", "shortest edge, in RK4 substeps of dt")                             \
  X(int, max_substeps, 20, "[1, 1000]", "-", "longest edge, in RK4 substeps of dt (n_t); >= min_substeps")     \
  X(int, extension_candidates, 4, "[1, 1000]", "-", "random (control, duration) pairs tried per extension; the " \
                                                    "nominal end state nearest the sample is kept")             \
  X(double, goal_bias, 0.1, "[0, 1]", "-", "probability of sampling the goal region")                          \
  X(double, heading_weight, 0.3, "[0, inf)", "m/rad", "distance weight of the wrapped heading difference")     \
  X(double, velocity_weight, 0.5, "[0, inf)", "s", "distance weight of the v_x difference")                     \
  X(double, yaw_rate_weight, 0.1, "[0, inf)", "m s/rad", "distance weight of the omega difference")             \
  X(double, cost_weight, 0.3, "[0, inf)", "m", "distance per unit of cost above the sampled cost bound")        \
  X(double, speed_bound_factor, 1.5, "[1, inf)", "-", "heuristic: the rover never exceeds this times max |v_cmd|") \
  X(double, clearance_margin, kDefaultClearanceMargin, "[0, 10]", "m",                                         \
    "hard check: every nominal substep keeps at least this rover-disc clearance to the nominal obstacles "     \
    "(less only if the start is closer: then the start's clearance); 0 = contact only")                       \
  X(int, max_nodes, 200000, "[2, 5e7]", "-", "tree size limit (memory guard); planning stops when reached")  \
  X(double, chance_bound, 1.0, "(0, 1]", "-",                                                               \
    "chance constraint: a branch whose nominal boundary risk P_nom = 1 - prod_i Phi(c_i / sigma_i) (chance.hpp) "\
    "exceeds it is pruned, as no route through it can meet an acceptance bound this low (the risk budget, "   \
    "risk_budget.hpp); 1 = off, the default: P_nom leaves out the tracking error, and at 0.01 it found fewer " \
    "plans within the budget than no pruning (docs/aorrt.md)")                                                \
  X(double, waypoint_bias, 0.3, "[0, 1]", "-",                                                               \
    "after advance or updateObstacles: the probability of sampling a state of the previous best path (the "   \
    "waypoint cache of Bruce & Veloso's ERRT) instead of a uniform one; a fresh tree has no cache")            \
  X(int, threads, 0, "[0, 256]", "-",                                                                         \
    "threads the batches run on; 0 = the hardware's (the plan does not depend on it, only the speed)")        \
  X(int, batch, 16, "[1, 4096]", "-",                                                                         \
    "iterations drawn together and extended against the tree as it stood before them (in parallel); the "   \
    "plan depends on the seed and the batch; 1 = the sequential algorithm")

struct AoRrtOptions {
#define RISKPLAN_DECLARE_FIELD(type, name, value, domain, unit, doc) type name{value};
  RISKPLAN_AORRT_OPTIONS_FIELDS(RISKPLAN_DECLARE_FIELD)
#undef RISKPLAN_DECLARE_FIELD

  /// Throws std::invalid_argument naming the first field out of its domain ("<where>alpha: must be in (0, 1), ...").
  void validate(const std::string& where = "AO-RRT option ") const;
  bool operator==(const AoRrtOptions& o) const;
};

/// The time limit an iteration budget runs under unless one is given: long enough that the iterations decide,
/// so the plan is the same on any machine of the same build (riskplan_plan --max-iterations, the service's
/// "iterations", riskplan plan --max-iterations; riskplan.planning.ITERATION_BUDGET_TIME_LIMIT_S in Python).
inline constexpr double kIterationBudgetTimeLimit = 300.0;

/// The one iteration-budget rule: `o` with max_iterations = `iterations`, and its time limit lifted to
/// kIterationBudgetTimeLimit unless `time_limit_given`.
inline void setIterationBudget(AoRrtOptions& o, std::int64_t iterations, bool time_limit_given) {
  o.max_iterations = iterations;
  if (!time_limit_given) o.time_limit = kIterationBudgetTimeLimit;
}

/// AO-RRT's edge cost without its risk term: effort (R_v v_cmd^2 + R_omega omega_cmd^2) T + time_weight T, for
/// command u held T seconds. AO-RRT checks it against the bound before it tracks the edge under M.
inline double nominalEdgeCost(const AoRrtOptions& o, const Eigen::Vector2d& u, double T) {
  return controlEffort(o.control, u, T) + o.time_weight * T;
}

/// AO-RRT's edge cost, the one definition the planner and path scoring (path_score.hpp) share:
/// nominalEdgeCost + risk_weight CVaR_alpha (cvar in m s) + unknown_cost_per_m unknown_m (the metres of the
/// reference in unknown space, unknown_space.hpp).
inline double edgeCost(const AoRrtOptions& o, const Eigen::Vector2d& u, double T, double cvar, double unknown_m) {
  return nominalEdgeCost(o, u, T) + o.risk_weight * cvar + o.unknown_cost_per_m * unknown_m;
}

/// Fields present in `j` override the defaults; unknown keys are rejected.
AoRrtOptions aorrtOptionsFromJson(const nlohmann::json& j);
nlohmann::json toJson(const AoRrtOptions& o);

}  // namespace riskplan::planning
