#include "riskplan/planning/risk_budget.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace riskplan::planning {

const char* toString(Nav2Code code) {
  switch (code) {
    case Nav2Code::kNone: return "NONE";
    case Nav2Code::kTimeout: return "TIMEOUT";
    case Nav2Code::kNoValidPath: return "NO_VALID_PATH";
  }
  return "UNKNOWN";
}

double checkedRiskBudget(double budget, const std::string& where) {
  if (!(std::isfinite(budget) && budget > 0.0 && budget <= 1.0)) {
    std::ostringstream msg;
    msg << where << ": expected a probability in (0, 1], got " << budget;
    throw std::invalid_argument(msg.str());
  }
  return budget;
}

BudgetVerdict budgetVerdict(const std::string& status, bool has_solution, double collision_probability,
                            double budget, bool timed_out) {
  checkedRiskBudget(budget);
  BudgetVerdict v;
  v.status = status;
  if (!has_solution) {
    v.nav2 = timed_out ? Nav2Code::kTimeout : Nav2Code::kNoValidPath;
    return v;
  }
  // a NaN prediction is never within a budget
  v.within = collision_probability <= budget;
  v.over = !v.within;
  if (v.over) {
    v.status = "over_risk_budget";
    v.nav2 = Nav2Code::kNoValidPath;
  }
  return v;
}

}  // namespace riskplan::planning
