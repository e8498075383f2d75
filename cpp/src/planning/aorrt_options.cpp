#include "riskplan/planning/aorrt_options.hpp"

#include <cmath>
#include <limits>
#include <type_traits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace riskplan::planning {
namespace {
[[noreturn]] void bad(const std::string& field, const std::string& problem) {
  throw std::invalid_argument("AO-RRT option " + field + ": " + problem);
}
/// A field's value from JSON, type-checked: integers must be integral and representable (no wrap-around of a
/// negative seed, no truncation of 1e20), reals finite.
template <typename T>
T fieldValue(const nlohmann::json& v, const std::string& name) {
  if (!v.is_number() || v.is_boolean()) bad(name, "must be a number");
  if constexpr (std::is_integral_v<T>) {
    if (!v.is_number_integer()) bad(name, "must be an integer");
    if (v.is_number_unsigned()) {
      const auto u = v.get<unsigned long long>();
      if (u > static_cast<unsigned long long>(std::numeric_limits<T>::max())) bad(name, "is too large");
    } else {
      const auto i = v.get<long long>();
      if (i < 0 && std::is_unsigned_v<T>) bad(name, "must be >= 0");
      if (std::is_signed_v<T> && (i < static_cast<long long>(std::numeric_limits<T>::min()) ||
                                  i > static_cast<long long>(std::numeric_limits<T>::max())))
        bad(name, "is out of range");
    }
    return v.get<T>();
  } else {
    const T x = v.get<T>();
    if (!std::isfinite(x)) bad(name, "must be finite");
    return x;
  }
}
}  // namespace

void AoRrtOptions::validate() const {
  if (!(std::isfinite(time_limit) && time_limit > 0.0 && time_limit <= kMaxTimeLimit))
    bad("time_limit", "must be in (0, " + std::to_string(kMaxTimeLimit) + "] s");
  if (max_iterations < 0 || max_iterations > kMaxIterations)
    bad("max_iterations", "must be in [0, " + std::to_string(kMaxIterations) + "]");
  if (!(std::isfinite(risk_weight) && risk_weight >= 0.0)) bad("risk_weight", "must be finite and >= 0");
  if (!(alpha > 0.0 && alpha < 1.0)) bad("alpha", "must be in (0, 1)");
  for (auto [v, n] : {std::pair{effort_weight_v, "effort_weight_v"}, {effort_weight_omega, "effort_weight_omega"},
                      {time_weight, "time_weight"}, {heading_weight, "heading_weight"},
                      {velocity_weight, "velocity_weight"}, {yaw_rate_weight, "yaw_rate_weight"},
                      {cost_weight, "cost_weight"}, {k_x, "k_x"}, {k_y, "k_y"}, {k_theta, "k_theta"}})
    if (!(std::isfinite(v) && v >= 0.0)) bad(n, "must be finite and >= 0");
  if (min_substeps < 1) bad("min_substeps", "must be >= 1");
  if (max_substeps < min_substeps || max_substeps > kMaxSubsteps)
    bad("max_substeps", "must be in [min_substeps, " + std::to_string(kMaxSubsteps) + "]");
  if (extension_candidates < 1 || extension_candidates > kMaxExtensionCandidates)
    bad("extension_candidates", "must be in [1, " + std::to_string(kMaxExtensionCandidates) + "]");
  if (!(goal_bias >= 0.0 && goal_bias <= 1.0)) bad("goal_bias", "must be in [0, 1]");
  if (!(speed_bound_factor >= 1.0)) bad("speed_bound_factor", "must be >= 1");
  if (!(std::isfinite(clearance_margin) && clearance_margin >= 0.0 && clearance_margin <= 10.0))
    bad("clearance_margin", "must be in [0, 10] m");
  if (max_nodes < 2 || max_nodes > kMaxNodes) bad("max_nodes", "must be in [2, " + std::to_string(kMaxNodes) + "]");
}

AoRrtOptions aorrtOptionsFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("AO-RRT options: expected a JSON object");
  AoRrtOptions o;
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool found = false;
#define RISKPLAN_FROM_JSON(type, name, def, unit, doc)                                    \
  if (it.key() == #name) {                                                                \
    o.name = fieldValue<type>(it.value(), #name);                                         \
    found = true;                                                                         \
  }
    RISKPLAN_AORRT_OPTIONS_FIELDS(RISKPLAN_FROM_JSON)
#undef RISKPLAN_FROM_JSON
    if (!found) throw std::invalid_argument("AO-RRT options: unknown key '" + it.key() + "'");
  }
  o.validate();
  return o;
}

nlohmann::json toJson(const AoRrtOptions& o) {
  nlohmann::json j;
#define RISKPLAN_TO_JSON(type, name, value, unit, doc) j[#name] = o.name;
  RISKPLAN_AORRT_OPTIONS_FIELDS(RISKPLAN_TO_JSON)
#undef RISKPLAN_TO_JSON
  return j;
}

}  // namespace riskplan::planning
