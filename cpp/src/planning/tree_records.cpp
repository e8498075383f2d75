#include "riskplan/planning/tree_records.hpp"

#include <nlohmann/json.hpp>

namespace riskplan::planning {

#define RISKPLAN_RECORD_TO_JSON_(type, name, value, doc) j[#name] = r.name;

nlohmann::json toJson(const TreeStats& r) {
  nlohmann::json j = nlohmann::json::object();
  RISKPLAN_TREE_STATS_FIELDS(RISKPLAN_RECORD_TO_JSON_)
  return j;
}

nlohmann::json toJson(const ReplanReport& r) {
  nlohmann::json j = nlohmann::json::object();
  RISKPLAN_REPLAN_REPORT_FIELDS(RISKPLAN_RECORD_TO_JSON_)
  return j;
}

#undef RISKPLAN_RECORD_TO_JSON_

}  // namespace riskplan::planning
