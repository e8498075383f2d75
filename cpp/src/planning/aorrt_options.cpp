#include "riskplan/planning/aorrt_options.hpp"

#include "riskplan/base/option_fields.hpp"

namespace riskplan::planning {

void AoRrtOptions::validate(const std::string& where) const {
  RISKPLAN_AORRT_OPTIONS_FIELDS(RISKPLAN_OPTION_CHECK_)
  if (max_substeps < min_substeps)
    base::fail(where, "max_substeps", "must be >= min_substeps (" + std::to_string(min_substeps) +
                                                   "), got " + std::to_string(max_substeps));
}

bool AoRrtOptions::operator==(const AoRrtOptions& o) const {
  bool equal = true;
  RISKPLAN_AORRT_OPTIONS_FIELDS(RISKPLAN_OPTION_EQUAL_)
  return equal;
}

AoRrtOptions aorrtOptionsFromJson(const nlohmann::json& j) {
  return RISKPLAN_OPTIONS_FROM_JSON(AoRrtOptions, RISKPLAN_AORRT_OPTIONS_FIELDS, j, "AO-RRT option ");
}

nlohmann::json toJson(const AoRrtOptions& o) {
  nlohmann::json j = nlohmann::json::object();
  RISKPLAN_AORRT_OPTIONS_FIELDS(RISKPLAN_OPTION_TO_JSON_)
  return j;
}

}  // namespace riskplan::planning
