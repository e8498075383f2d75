#include "riskplan/dynamics/rover_params.hpp"

#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "riskplan/base/option_fields.hpp"

namespace riskplan::dynamics {

void RoverParams::validate(const std::string& where) const {
  RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_OPTION_CHECK_)
  if (!(v_cmd_min < v_cmd_max)) base::fail(where, "v_cmd_max", "must be > v_cmd_min");
  if (!(omega_cmd_min < omega_cmd_max)) base::fail(where, "omega_cmd_max", "must be > omega_cmd_min");
}

bool RoverParams::operator==(const RoverParams& o) const {
  bool equal = true;
  RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_OPTION_EQUAL_)
  return equal;
}

nlohmann::json toJson(const RoverParams& p) {
  nlohmann::json j;
#define RISKPLAN_TO_JSON(type, name, value, domain, unit, doc) j[#name] = p.name;
  RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_TO_JSON)
#undef RISKPLAN_TO_JSON
  return j;
}

RoverParams roverParamsFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("rover parameters: expected a JSON object");
  RoverParams p;
  std::size_t known = 0;
#define RISKPLAN_FROM_JSON(type, name, value, domain, unit, doc)                                       \
  if (!j.contains(#name)) throw std::invalid_argument("rover parameters: missing '" #name "'"); \
  if (!j.at(#name).is_number()) throw std::invalid_argument("rover parameters: '" #name "' must be a number"); \
  p.name = j.at(#name).get<type>();                                                            \
  ++known;
  RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_FROM_JSON)
#undef RISKPLAN_FROM_JSON
  if (j.size() != known) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      bool found = false;
#define RISKPLAN_KNOWN(type, name, value, domain, unit, doc) found = found || it.key() == #name;
      RISKPLAN_ROVER_PARAMS_FIELDS(RISKPLAN_KNOWN)
#undef RISKPLAN_KNOWN
      if (!found) throw std::invalid_argument("rover parameters: unknown key '" + it.key() + "'");
    }
  }
  p.validate();
  return p;
}

}  // namespace riskplan::dynamics
