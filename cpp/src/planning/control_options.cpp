#include "riskplan/planning/control_options.hpp"

#include "riskplan/base/option_fields.hpp"

namespace riskplan::planning {

void ControlOptions::validate(const std::string& where) const {
  RISKPLAN_CONTROL_OPTIONS_FIELDS(RISKPLAN_OPTION_CHECK_)
}

bool ControlOptions::operator==(const ControlOptions& o) const {
  bool equal = true;
  RISKPLAN_CONTROL_OPTIONS_FIELDS(RISKPLAN_OPTION_EQUAL_)
  return equal;
}

ControlOptions controlOptionsFromJson(const nlohmann::json& j, const std::string& where) {
  return RISKPLAN_OPTIONS_FROM_JSON(ControlOptions, RISKPLAN_CONTROL_OPTIONS_FIELDS, j, where);
}

ControlOptions ControlOptions::fromJson(const nlohmann::json& j, const std::string& where) {
  return controlOptionsFromJson(j, where);
}

nlohmann::json toJson(const ControlOptions& o) {
  nlohmann::json j = nlohmann::json::object();
  RISKPLAN_CONTROL_OPTIONS_FIELDS(RISKPLAN_OPTION_TO_JSON_)
  return j;
}

}  // namespace riskplan::planning
