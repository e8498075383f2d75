// The on-board planning service: `riskplan_plan --serve` reads JSON-lines
// requests and answers each with one JSON line, keeping one AO-RRT tree
// (planning/aorrt.hpp) between requests. The protocol, one JSON object per
// line with an "op" key:
//
//   {"op": "plan", "iterations": N, "time_limit": S, "fresh": false,
//    "start": [5], "goal": [5],              grow the kept tree by N iterations (S s at most; both optional:
//    "risk_budget": P}                        the options' budget) and answer the best plan as a
//                                             riskplan.trajectory/1 document judged by the risk budget (P, else
//                                             the service's; planning/risk_budget.hpp): "status" is
//                                             over_risk_budget when its collision probability exceeds it, with
//                                             "risk_budget", "nav2_error_code" and "nav2_error"; "fresh" starts a
//                                             new tree; a new "goal" (or a "start" that is not the root) starts a
//                                             new problem
//   {"op": "advance", "state": [5], "time": T} the committed prefix ends T s along the plan at state
//   {"op": "update", "scenario": {...}}         new obstacles: a scenario document in the file format (the same
//                                             workspace, rover and goal; its start is ignored)
//   {"op": "stats"}                           the tree's statistics, the options, requests served
//   {"op": "quit"}                            answer, then stop (end of input stops too)
//
// Every answer carries "op", "ok": true and "timings" (request_s: the whole request, and the operation's own);
// a request that cannot be served gets {"error": "..."} (naming the key and the problem) and the service goes
// on. Units: metres, seconds, radians.
#pragma once

#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>

#include "riskplan/io/json_io.hpp"
#include "riskplan/planning/aorrt.hpp"
#include "riskplan/planning/risk_budget.hpp"

namespace riskplan::service {

class PlanService {
 public:
  /// The problem of `scenario` with the model and set M; `options` the planner's; `risk_budget` the acceptance
  /// bound every plan answer is judged by (checked: planning::checkedRiskBudget).
  PlanService(const io::ScenarioData& scenario, const dynamics::RoverModel& model,
              const io::ConformalData& conformal, const planning::AoRrtOptions& options,
              double risk_budget = planning::kDefaultRiskBudget);
  ~PlanService();

  /// One request line to one answer line (no newline). Never throws for a bad request: it answers {"error"}.
  std::string handle(const std::string& line);
  /// True after a "quit" request.
  bool done() const { return done_; }

 private:
  nlohmann::json dispatch(const nlohmann::json& request);
  nlohmann::json plan(const nlohmann::json& request);
  nlohmann::json advance(const nlohmann::json& request);
  nlohmann::json update(const nlohmann::json& request);
  nlohmann::json stats() const;
  void newProblem(const planning::State& start, const planning::State& goal);

  io::ScenarioData scenario_;
  dynamics::RoverModel model_;
  io::ConformalData conformal_;
  planning::TrackingSpread spread_;
  planning::AoRrtOptions options_;
  double risk_budget_;
  std::unique_ptr<planning::AoRrtPlanner> planner_;
  long requests_ = 0, errors_ = 0;
  bool done_ = false;
};

}  // namespace riskplan::service
