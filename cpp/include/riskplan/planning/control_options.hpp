// How the rover executes a plan and what its control costs: the Kanayama
// tracking gains and the effort weights, in one struct described by one field
// list (RISKPLAN_CONTROL_OPTIONS_FIELDS). AO-RRT's and the refiners' options
// nest it (AoRrtOptions::control, riskplan.refine.RefineOptions.control);
// path scoring, OMPL's cost, the collision probability and the trajectory
// metrics read it; Python reads the same struct through the bindings
// (riskplan._core.ControlOptions, generated from the list), so the numbers
// are written once.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>

namespace riskplan::planning {

// X(type, name, default, domain, unit, description); domain in the notation of base/option_domain.hpp.
#define RISKPLAN_CONTROL_OPTIONS_FIELDS(X)                                                                     \
  X(double, k_x, 2.0, "[0, inf)", "1/s", "Kanayama along-track gain")                                           \
  X(double, k_y, 6.0, "[0, inf)", "1/m^2", "Kanayama cross-track gain")                                         \
  X(double, k_theta, 4.9, "[0, inf)", "1/m", "Kanayama heading gain (2 sqrt(k_y): critically damped)")          \
  X(double, effort_weight_v, 1.0, "[0, inf)", "s/m^2", "R_v: effort weight of v_cmd^2 per second")              \
  X(double, effort_weight_omega, 0.1, "[0, inf)", "s/rad^2", "R_omega: effort weight of omega_cmd^2 per second")

struct ControlOptions {
#define RISKPLAN_DECLARE_FIELD(type, name, value, domain, unit, doc) type name{value};
  RISKPLAN_CONTROL_OPTIONS_FIELDS(RISKPLAN_DECLARE_FIELD)
#undef RISKPLAN_DECLARE_FIELD

  /// Throws std::invalid_argument "<where>k_x: must be in [0, inf), got -1" for the first field out of its domain.
  void validate(const std::string& where = "control option ") const;
  bool operator==(const ControlOptions& o) const;
  bool operator!=(const ControlOptions& o) const { return !(*this == o); }
  /// As a nested field of another table (AoRrtOptions::control): controlOptionsFromJson.
  static ControlOptions fromJson(const nlohmann::json& j, const std::string& where);
};

/// Fields present in `j` override the defaults; unknown keys are rejected; `where` prefixes every message.
ControlOptions controlOptionsFromJson(const nlohmann::json& j, const std::string& where = "control option ");
nlohmann::json toJson(const ControlOptions& c);

/// Effort rate of command u = (v_cmd, omega_cmd): R_v v_cmd^2 + R_omega omega_cmd^2 (per second).
inline double effortRate(const ControlOptions& c, const Eigen::Vector2d& u) {
  return c.effort_weight_v * u[0] * u[0] + c.effort_weight_omega * u[1] * u[1];
}

/// Effort of command u held for `duration` s: (R_v v_cmd^2 + R_omega omega_cmd^2) duration. The paper's
/// control cost is its sum over the edges; riskplan.planning.control.control_effort is the Python twin.
inline double controlEffort(const ControlOptions& c, const Eigen::Vector2d& u, double duration) {
  return effortRate(c, u) * duration;
}

}  // namespace riskplan::planning
