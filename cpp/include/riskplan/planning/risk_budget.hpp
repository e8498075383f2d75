// The risk budget's verdict: whether a plan may be handed over to be driven.
//
// The *risk budget* is the acceptance bound: the largest predicted collision
// probability (stage metrics' collision_probability, collision_probability.hpp)
// a plan may have and still be driven. A plan above it is still written, for
// inspection, with status "over_risk_budget" and nav2's NO_VALID_PATH. This
// one function decides it for every entry point: riskplan_plan (one shot and
// --serve), the binding, riskplan.plan and the drive's route check
// (python/riskplan/planning/risk_budget.py says why the default is 0.01).
//
// It is not AoRrtOptions::chance_bound, the search's pruning bound of the
// chance constraint (chance.hpp), which bounds a lower bound of the same
// prediction inside AO-RRT and is off (1) by default.
#pragma once

#include <string>

namespace riskplan::planning {

/// The risk budget's default (header comment).
inline constexpr double kDefaultRiskBudget = 0.01;

/// nav2's ComputePathToPose error codes a plan's status maps to (nav2_msgs/action/ComputePathToPose).
enum class Nav2Code : int { kNone = 0, kTimeout = 207, kNoValidPath = 208 };

/// The name of a code as nav2 spells it ("NONE", "TIMEOUT", "NO_VALID_PATH").
const char* toString(Nav2Code code);

/// `budget` when it is a probability in (0, 1]; else std::invalid_argument "<where>: expected a probability in
/// (0, 1], got <budget>". The one check of a risk budget's domain.
double checkedRiskBudget(double budget, const std::string& where = "risk_budget");

/// What the budget says of one plan.
struct BudgetVerdict {
  bool within = false;     ///< there is a plan and its collision probability is <= the budget
  bool over = false;       ///< there is a plan and its collision probability is > the budget
  std::string status;      ///< the status to report: the planner's own, or "over_risk_budget" when over
  Nav2Code nav2 = Nav2Code::kNone;  ///< NONE within; NO_VALID_PATH over or without a plan (TIMEOUT: timed_out)
};

/// The verdict on a plan of status `status` (the planner's), with a plan (`has_solution`) whose predicted
/// collision probability is `collision_probability`, under `budget` (checked: checkedRiskBudget). A plan
/// exactly at the budget is within it. `timed_out`: without a plan, the planner used its whole time budget
/// (nav2's TIMEOUT rather than NO_VALID_PATH).
BudgetVerdict budgetVerdict(const std::string& status, bool has_solution, double collision_probability,
                            double budget, bool timed_out = false);

}  // namespace riskplan::planning
