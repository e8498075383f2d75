// Options of the risk-aware AO-RRT planner: one field list, from which the
// struct, its validation, JSON reading and the Python keyword constructor,
// properties and __repr__ are generated.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>

#include "riskplan/planning/control_options.hpp"
#include "riskplan/planning/problem.hpp"

namespace riskplan::planning {

// X(type, name, default, unit, description). The gains and effort weights take their defaults from
// ControlOptions (control_options.hpp), their one definition.
// Upper bounds validate() enforces: beyond them a value is a mistake (or would exhaust memory), not a plan.
inline constexpr double kMaxTimeLimit = 1e6;                  ///< s
inline constexpr std::int64_t kMaxIterations = 1'000'000'000'000;
inline constexpr int kMaxSubsteps = 1000;                     ///< per edge (the ensemble keeps M x n states)
inline constexpr int kMaxExtensionCandidates = 1000;
inline constexpr int kMaxNodes = 50'000'000;

#define RISKPLAN_AORRT_OPTIONS_FIELDS(X)                                                                         \
  X(double, time_limit, 1.0, "s", "wall-clock budget; planning stops at the first iteration past it")            \
  X(std::int64_t, max_iterations, 0, "-", "iteration budget; 0 = no limit (then time_limit decides)")            \
  X(std::uint64_t, seed, 1, "-", "seed of the planner's own random generator (no global state)")                \
  X(double, risk_weight, 100.0, "1/(m s)",                                                                      \
    "w_risk: weight of the edge CVaR in the edge cost; 0 = risk-neutral (default chosen on 23 maps, checked on 20 "  \
    "held-out ones: docs/aorrt.md)")                                                                             \
  X(double, alpha, 0.01, "-", "CVaR tail probability, for both the edge CVaR over M and RiskSDF's kappa(alpha)") \
  X(double, effort_weight_v, ControlOptions{}.effort_weight_v, "s/m^2",                                          \
    "R_v: effort weight of v_cmd^2 per second")                                                                 \
  X(double, effort_weight_omega, ControlOptions{}.effort_weight_omega, "s/rad^2",                                  \
    "R_omega: effort weight of omega_cmd^2 per second")                                                         \
  X(double, time_weight, 0.2, "1/s", "cost per second of travel (keeps the planner from crawling)")              \
  X(int, min_substeps, 5, "-", "shortest edge, in RK4 substeps of dt")                                           \
  X(int, max_substeps, 20, "-", "longest edge, in RK4 substeps of dt (n_t)")                                     \
  X(int, extension_candidates, 4, "-", "random (control, duration) pairs tried per extension; the nominal "     \
                                       "end state nearest the sample is kept")                                   \
  X(double, goal_bias, 0.1, "-", "probability of sampling the goal region")                                      \
  X(double, heading_weight, 0.3, "m/rad", "distance weight of the wrapped heading difference")                  \
  X(double, velocity_weight, 0.5, "s", "distance weight of the v_x difference")                                  \
  X(double, yaw_rate_weight, 0.1, "m s/rad", "distance weight of the omega difference")                          \
  X(double, cost_weight, 0.3, "m", "distance per unit of cost above the sampled cost bound")                     \
  X(double, speed_bound_factor, 1.5, "-", "heuristic: the rover never exceeds this times max |v_cmd|")           \
  X(double, k_x, ControlOptions{}.k_x, "1/s", "Kanayama along-track gain")                                      \
  X(double, k_y, ControlOptions{}.k_y, "1/m^2", "Kanayama cross-track gain")                                    \
  X(double, k_theta, ControlOptions{}.k_theta, "1/m", "Kanayama heading gain")                                  \
  X(double, clearance_margin, kDefaultClearanceMargin, "m",                                                    \
    "hard check: every nominal substep keeps at least this rover-disc clearance to the nominal obstacles "     \
    "(less only if the start is closer: then the start's clearance); 0 = contact only")                       \
  X(int, max_nodes, 200000, "-", "tree size limit (memory guard); planning stops when reached")

struct AoRrtOptions {
#define RISKPLAN_DECLARE_FIELD(type, name, value, unit, doc) type name{value};
  RISKPLAN_AORRT_OPTIONS_FIELDS(RISKPLAN_DECLARE_FIELD)
#undef RISKPLAN_DECLARE_FIELD

  /// Throws std::invalid_argument naming the first field out of its domain.
  void validate() const;

  /// The gains and effort weights of these options.
  ControlOptions control() const { return {k_x, k_y, k_theta, effort_weight_v, effort_weight_omega}; }
};

/// Fields present in `j` override the defaults; unknown keys are rejected.
AoRrtOptions aorrtOptionsFromJson(const nlohmann::json& j);
nlohmann::json toJson(const AoRrtOptions& o);

}  // namespace riskplan::planning
