// Rover parameters: the one definition both languages read.
//
// The field list below is the single source: the C++ struct, its JSON
// round-trip and the Python properties, keyword constructor and __repr__
// (cpp/bindings/dynamics_py.cpp) are all generated from it. The model file
// stores the parameters it was trained with, so C++ and JAX load the same
// numbers from the same file.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

namespace riskplan::dynamics {

// X(type, name, default, domain, unit, description); domains in the notation of base/option_domain.hpp
#define RISKPLAN_ROVER_PARAMS_FIELDS(X)                                                           \
  X(double, tau_v, 0.30, "(0, inf)", "s", "time constant of the linear-velocity response v_dot = (v_cmd - v) / tau_v") \
  X(double, tau_omega, 0.20, "(0, inf)", "s",                                                   \
    "time constant of the yaw-rate response omega_dot = (omega_cmd - omega) / tau_omega")        \
  X(double, v_cmd_min, -0.20, "(-inf, inf)", "m/s", "lowest linear-velocity command")           \
  X(double, v_cmd_max, 0.50, "(-inf, inf)", "m/s", "highest linear-velocity command (> v_cmd_min)") \
  X(double, omega_cmd_min, -1.00, "(-inf, inf)", "rad/s", "lowest yaw-rate command")            \
  X(double, omega_cmd_max, 1.00, "(-inf, inf)", "rad/s", "highest yaw-rate command (> omega_cmd_min)") \
  X(double, dt, 0.05, "(0, inf)", "s", "fixed step of the RK4 integrator (one substep)")

struct RoverParams {
#define RISKPLAN_DECLARE_FIELD(type, name, value, domain, unit, doc) type name{value};
  RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_DECLARE_FIELD)
#undef RISKPLAN_DECLARE_FIELD

  /// Throws std::invalid_argument naming the first field out of its domain.
  void validate(const std::string& where = "rover parameter ") const;
  bool operator==(const RoverParams& o) const;
};

/// {"tau_v": ..., ...}; every field present.
nlohmann::json toJson(const RoverParams& p);
/// Reads every field (all required, unknown keys rejected); validates.
RoverParams roverParamsFromJson(const nlohmann::json& j);

}  // namespace riskplan::dynamics
