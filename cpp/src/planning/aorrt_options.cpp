#include "riskplan/planning/aorrt_options.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace riskplan::planning {
namespace {
[[noreturn]] void bad(const std::string& field, const std::string& problem) {
  throw std::invalid_argument("AO-RRT option " + field + ": " + problem);
}
}  // namespace

void AoRrtOptions::validate() const {
  if (!(std::isfinite(time_limit) && time_limit > 0.0)) bad("time_limit", "must be finite and > 0");
  if (max_iterations < 0) bad("max_iterations", "must be >= 0");
  if (!(std::isfinite(risk_weight) && risk_weight >= 0.0)) bad("risk_weight", "must be finite and >= 0");
  if (!(alpha > 0.0 && alpha < 1.0)) bad("alpha", "must be in (0, 1)");
  for (auto [v, n] : {std::pair{effort_weight_v, "effort_weight_v"}, {effort_weight_omega, "effort_weight_omega"},
                      {time_weight, "time_weight"}, {heading_weight, "heading_weight"},
                      {velocity_weight, "velocity_weight"}, {yaw_rate_weight, "yaw_rate_weight"},
                      {cost_weight, "cost_weight"}, {k_x, "k_x"}, {k_y, "k_y"}, {k_theta, "k_theta"}})
    if (!(std::isfinite(v) && v >= 0.0)) bad(n, "must be finite and >= 0");
  if (min_substeps < 1) bad("min_substeps", "must be >= 1");
  if (max_substeps < min_substeps) bad("max_substeps", "must be >= min_substeps");
  if (extension_candidates < 1) bad("extension_candidates", "must be >= 1");
  if (!(goal_bias >= 0.0 && goal_bias <= 1.0)) bad("goal_bias", "must be in [0, 1]");
  if (!(speed_bound_factor >= 1.0)) bad("speed_bound_factor", "must be >= 1");
  if (max_nodes < 2) bad("max_nodes", "must be >= 2");
}

AoRrtOptions aorrtOptionsFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("AO-RRT options: expected a JSON object");
  AoRrtOptions o;
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool found = false;
#define RISKPLAN_FROM_JSON(type, name, def, unit, doc)                                    \
  if (it.key() == #name) {                                                                \
    if (!it.value().is_number()) bad(#name, "must be a number");                          \
    o.name = it.value().get<type>();                                                      \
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
