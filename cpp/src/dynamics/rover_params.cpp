#include "riskplan/dynamics/rover_params.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace riskplan::dynamics {

void RoverParams::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(std::isfinite(v) && v > 0.0))
      throw std::invalid_argument(std::string("rover parameter ") + name + " must be finite and > 0, got " +
                                  std::to_string(v));
  };
  positive(tau_v, "tau_v");
  positive(tau_omega, "tau_omega");
  positive(dt, "dt");
  if (!(std::isfinite(v_cmd_min) && std::isfinite(v_cmd_max) && v_cmd_min < v_cmd_max))
    throw std::invalid_argument("rover parameters: need finite v_cmd_min < v_cmd_max");
  if (!(std::isfinite(omega_cmd_min) && std::isfinite(omega_cmd_max) && omega_cmd_min < omega_cmd_max))
    throw std::invalid_argument("rover parameters: need finite omega_cmd_min < omega_cmd_max");
}

nlohmann::json toJson(const RoverParams& p) {
  nlohmann::json j;
#define RISKPLAN_TO_JSON(type, name, value, unit, doc) j[#name] = p.name;
  RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_TO_JSON)
#undef RISKPLAN_TO_JSON
  return j;
}

RoverParams roverParamsFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("rover parameters: expected a JSON object");
  RoverParams p;
  std::size_t known = 0;
#define RISKPLAN_FROM_JSON(type, name, value, unit, doc)                                       \
  if (!j.contains(#name)) throw std::invalid_argument("rover parameters: missing '" #name "'"); \
  if (!j.at(#name).is_number()) throw std::invalid_argument("rover parameters: '" #name "' must be a number"); \
  p.name = j.at(#name).get<type>();                                                            \
  ++known;
  RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_FROM_JSON)
#undef RISKPLAN_FROM_JSON
  if (j.size() != known) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool found = false;
#define RISKPLAN_KNOWN(type, name, value, unit, doc) found = found || it.key() == #name;
      RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_KNOWN)
#undef RISKPLAN_KNOWN
      if (!found) throw std::invalid_argument("rover parameters: unknown key '" + it.key() + "'");
    }
  }
  p.validate();
  return p;
}

}  // namespace riskplan::dynamics
