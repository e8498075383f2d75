#include "riskplan/service/plan_service.hpp"

#include <chrono>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace riskplan::service {
namespace {

using io::ConformalData;
using io::ScenarioData;

using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

[[noreturn]] void bad(const std::string& key, const std::string& problem) {
  throw std::invalid_argument("request: " + key + ": " + problem);
}

planning::State state(const nlohmann::json& j, const std::string& key) {
  if (!j.is_array() || j.size() != 5) bad(key, "expected a list of 5 numbers [x, y, theta, v_x, omega]");
  planning::State x;
  for (int i = 0; i < 5; ++i) {
    if (!j[i].is_number() || j[i].is_boolean()) bad(key + "[" + std::to_string(i) + "]", "expected a number");
    x[i] = j[i].get<double>();
  }
  return x;
}

}  // namespace

PlanService::PlanService(const ScenarioData& scenario, const dynamics::RoverModel& model,
                         const ConformalData& conformal, const planning::AoRrtOptions& options,
                         double risk_budget)
    : scenario_(scenario),
      model_(model),
      conformal_(conformal),
      spread_(io::trackingSpread(conformal)),
      options_(options),
      risk_budget_(planning::checkedRiskBudget(risk_budget)) {
  newProblem(scenario.start, scenario.goal);
}

PlanService::~PlanService() = default;

void PlanService::newProblem(const planning::State& start, const planning::State& goal) {
  if (planner_) scenario_.obstacles = planner_->problem().field->obstacles();  // the map as the last update left it
  scenario_.start = start;
  scenario_.goal = goal;
  planner_ = std::make_unique<planning::AoRrtPlanner>(io::planningProblem(scenario_, model_, conformal_), options_);
}

std::string PlanService::handle(const std::string& line) {
  const auto t0 = Clock::now();
  ++requests_;
  nlohmann::json answer;
  try {
    nlohmann::json request;
    try {
      request = nlohmann::json::parse(line);
    } catch (const nlohmann::json::exception& e) {
      throw std::invalid_argument(std::string("request: not valid JSON: ") + e.what());
    }
    if (!request.is_object()) throw std::invalid_argument("request: expected a JSON object with an \"op\" key");
    if (!request.contains("op") || !request["op"].is_string())
      throw std::invalid_argument("request: op: expected one of plan, advance, update, stats, quit");
    answer = dispatch(request);
    answer["op"] = request["op"];
    answer["ok"] = true;
  } catch (const std::invalid_argument& e) {
    ++errors_;
    answer = {{"error", e.what()}};
  } catch (const nlohmann::json::exception& e) {
    ++errors_;
    answer = {{"error", std::string("request: malformed: ") + e.what()}};
  } catch (const std::bad_alloc&) {
    ++errors_;
    answer = {{"error", "out of memory (a smaller max_nodes or iteration budget bounds the tree)"}};
  }
  answer["timings"]["request_s"] = seconds(t0, Clock::now());
  return answer.dump();
}

nlohmann::json PlanService::dispatch(const nlohmann::json& request) {
  const std::string op = request["op"].get<std::string>();
  if (op == "plan") return plan(request);
  if (op == "advance") return advance(request);
  if (op == "update") return update(request);
  if (op == "stats") return stats();
  if (op == "quit") {
    done_ = true;
    return nlohmann::json::object();
  }
  bad("op", "expected one of plan, advance, update, stats, quit, got '" + op + "'");
}

nlohmann::json PlanService::plan(const nlohmann::json& request) {
  for (auto it = request.begin(); it != request.end(); ++it)
    if (it.key() != "op" && it.key() != "iterations" && it.key() != "time_limit" && it.key() != "fresh" &&
        it.key() != "start" && it.key() != "goal" && it.key() != "risk_budget")
      bad(it.key(), "unknown key (plan takes iterations, time_limit, fresh, start, goal, risk_budget)");
  planning::AoRrtOptions o = options_;
  if (request.contains("iterations")) {
    const auto& n = request["iterations"];
    if (!n.is_number_integer() || n.get<long long>() < 1) bad("iterations", "expected an integer >= 1");
    planning::setIterationBudget(o, n.get<std::int64_t>(), false);  // the time limit below may still be given
  }
  double budget = risk_budget_;
  if (request.contains("risk_budget")) {
    const auto& b = request["risk_budget"];
    if (!b.is_number() || b.is_boolean()) bad("risk_budget", "expected a probability in (0, 1]");
    budget = planning::checkedRiskBudget(b.get<double>(), "request: risk_budget");
  }
  if (request.contains("time_limit")) {
    const auto& t = request["time_limit"];
    if (!t.is_number() || t.is_boolean()) bad("time_limit", "expected a number of seconds");
    o.time_limit = t.get<double>();
  }
  o.validate("request: ");
  const planning::State start = request.contains("start") ? state(request["start"], "start") : planner_->problem().start;
  const planning::State goal = request.contains("goal") ? state(request["goal"], "goal") : planner_->problem().goal;
  if (goal != planner_->problem().goal || start != planner_->problem().start) newProblem(start, goal);
  planner_->setOptions(o);
  if (request.contains("fresh")) {
    if (!request["fresh"].is_boolean()) bad("fresh", "expected true or false");
    if (request["fresh"].get<bool>()) planner_->clear();
  }
  const auto t0 = Clock::now();
  const planning::AoRrtResult r = planner_->grow();
  const double plan_s = seconds(t0, Clock::now());
  nlohmann::json answer = io::trajectoryJson(scenario_.name, planner_->problem(), r, o, &spread_);
  io::judgeBudget(answer, r, o, budget);
  answer["stats"] = planning::toJson(r.stats);
  answer["timings"]["plan_s"] = plan_s;
  answer["timings"]["metrics_s"] = seconds(t0, Clock::now()) - plan_s;
  return answer;
}

nlohmann::json PlanService::advance(const nlohmann::json& request) {
  for (auto it = request.begin(); it != request.end(); ++it)
    if (it.key() != "op" && it.key() != "state" && it.key() != "time") bad(it.key(), "unknown key (advance takes state, time)");
  if (!request.contains("state")) bad("state", "missing required key");
  if (!request.contains("time") || !request["time"].is_number() || request["time"].is_boolean())
    bad("time", "expected the committed prefix's duration, s");
  const planning::ReplanReport r = planner_->advance(state(request["state"], "state"), request["time"].get<double>());
  nlohmann::json answer = {{"report", planning::toJson(r)}};
  answer["timings"]["advance_s"] = r.time_s;
  return answer;
}

nlohmann::json PlanService::update(const nlohmann::json& request) {
  for (auto it = request.begin(); it != request.end(); ++it)
    if (it.key() != "op" && it.key() != "scenario") bad(it.key(), "unknown key (update takes scenario)");
  if (!request.contains("scenario")) bad("scenario", "missing required key (a scenario document)");
  nlohmann::json doc = request["scenario"];
  if (doc.is_object()) {  // the start and goal checks are the root's and the tree's: keep the service's own
    const auto& p = planner_->problem();
    doc["start"] = std::vector<double>(p.start.data(), p.start.data() + 5);
    doc["goal"] = std::vector<double>(p.goal.data(), p.goal.data() + 5);
  }
  const ScenarioData s = io::parseScenario(doc, "request: scenario");
  if (s.workspace != scenario_.workspace || s.robot_radius != scenario_.robot_radius)
    bad("scenario", "must keep the workspace and the rover radius of the service's problem");
  const planning::ReplanReport r = planner_->updateObstacles(risk::ObstacleField(s.obstacles, s.robot_radius));
  nlohmann::json answer = {{"report", planning::toJson(r)}};
  answer["timings"]["update_s"] = r.time_s;
  return answer;
}

nlohmann::json PlanService::stats() const {
  const planning::AoRrtResult r = planner_->result();
  nlohmann::json answer = {{"stats", planning::toJson(r.stats)}, {"has_solution", r.has_solution}, {"cost", r.cost},
                           {"threads", planner_->threads()}, {"requests", requests_}, {"errors", errors_}};
  answer["options"] = planning::toJson(options_);
  answer["risk_budget"] = risk_budget_;
  return answer;
}

}  // namespace riskplan::service
