// riskplan_plan: the on-board planner. Plans with risk-aware AO-RRT from a
// scenario (JSON), a model file and a conformal set, and writes the
// trajectory JSON (format riskplan.trajectory/1). No Python at run time.
//
//   riskplan_plan --scenario scenario.json --model model.json --conformal conformal.json
//                 [--options options.json] [--time-limit S] [--max-iterations N] [--seed N]
//                 [--risk-weight W] [--threads N] [--risk-budget P] --out trajectory.json
//   riskplan_plan --serve --scenario ... --model ... --conformal ... [--options ...]
//                 (a planning service on stdin/stdout: service/plan_service.hpp)
//
// Exit status: 0 solved (or the service ended), 3 no solution within the budget or a plan over the risk budget
// (written, its status over_risk_budget), 2 bad input; --help prints the usage.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "riskplan/io/json_io.hpp"
#include "riskplan/service/plan_service.hpp"
#include "riskplan/planning/risk_budget.hpp"

using namespace riskplan;

namespace {
constexpr const char* kUsage =
    "usage: riskplan_plan --scenario S.json --model M.json --conformal C.json --out T.json\n"
    "       [--options O.json] [--time-limit S] [--max-iterations N] [--seed N] [--risk-weight W] [--threads N]\n"
    "       [--risk-budget P]\n"
    "       riskplan_plan --serve --scenario S.json --model M.json --conformal C.json [--options O.json]\n"
    "\n"
    "Plans the scenario with risk-aware AO-RRT (C++, no Python) and writes the\n"
    "trajectory (riskplan.trajectory/1 JSON).\n"
    "  --scenario S.json     scenario (riskplan check NAME --write-json S.json writes one)\n"
    "  --model M.json        residual model file (riskplan.residual/1)\n"
    "  --conformal C.json    conformal disturbance set M\n"
    "  --out T.json          trajectory output\n"
    "  --options O.json      AO-RRT options (any AoRrtOptions fields; the flags below override them)\n"
    "  --time-limit S        wall-clock budget, seconds (default 1)\n"
    "  --max-iterations N    iteration budget (0 = none): the same plan on any machine of the same build; the\n"
    "                        time limit becomes 300 s unless given, so that the iterations decide\n"
    "  --seed N              seed of the planner's generator (non-negative integer)\n"
    "  --risk-weight W       w_risk, weight of the edge CVaR (0 = risk-neutral)\n"
    "  --threads N           threads (0 = the hardware's; the plan does not depend on it)\n"
    "  --risk-budget P       the largest predicted collision probability a plan may have (default 0.01): one\n"
    "                        above it is written with status over_risk_budget, exit 3\n"
    "  --serve               a planning service: JSON-lines requests on stdin (plan, advance, update, stats,\n"
    "                        quit), one JSON answer line each on stdout; the tree is kept between requests;\n"
    "                        every plan answer is judged by --risk-budget (a request's \"risk_budget\" overrides it)\n"
    "exit status: 0 solved (or the service ended), 3 no solution or over the risk budget, 2 bad input\n";

int usage(const std::string& msg) {
  std::cerr << "error: " << msg << "\n" << kUsage;
  return 2;
}

double parseNumber(const std::string& flag, const std::string& text) {
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v))
    throw std::invalid_argument(flag + ": expected a finite number, got '" + text + "'");
  return v;
}

/// A non-negative integer of at most `max` (decimal digits only: no sign, no exponent).
std::uint64_t parseCount(const std::string& flag, const std::string& text, std::uint64_t max) {
  if (text.empty() || text.size() > 20 || text.find_first_not_of("0123456789") != std::string::npos)
    throw std::invalid_argument(flag + ": expected a non-negative integer, got '" + text + "'");
  const unsigned long long v = std::stoull(text);
  if (v > max) throw std::invalid_argument(flag + ": at most " + std::to_string(max) + ", got " + text);
  return v;
}
/// The service loop: one answer line per request line, flushed; end of input or "quit" ends it with status 0.
int serveRequests(const io::ScenarioData& s, const dynamics::RoverModel& model, const io::ConformalData& m,
                  const planning::AoRrtOptions& options, double risk_budget) {
  service::PlanService planner(s, model, m, options, risk_budget);
  std::string line;
  while (!planner.done() && std::getline(std::cin, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank lines are no requests
    std::cout << planner.handle(line) << std::endl;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario, model, conformal, options_path, out;
  std::string time_limit, seed, risk_weight, max_iterations, threads, risk_budget;
  bool serve = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    }
    if (a == "--serve") {
      serve = true;
      continue;
    }
    if (i + 1 >= argc) return usage("missing value after " + a);
    const std::string v = argv[++i];
    if (a == "--scenario") scenario = v;
    else if (a == "--model") model = v;
    else if (a == "--conformal") conformal = v;
    else if (a == "--options") options_path = v;
    else if (a == "--out") out = v;
    else if (a == "--time-limit") time_limit = v;
    else if (a == "--seed") seed = v;
    else if (a == "--risk-weight") risk_weight = v;
    else if (a == "--max-iterations") max_iterations = v;
    else if (a == "--threads") threads = v;
    else if (a == "--risk-budget") risk_budget = v;
    else return usage("unknown option " + a);
  }
  if (scenario.empty() || model.empty() || conformal.empty() || (out.empty() && !serve))
    return usage(serve ? "--scenario, --model and --conformal are required"
                       : "--scenario, --model, --conformal and --out are required");
  try {
    // options first (the flags override the file), so a bad flag is reported before any file is read
    planning::AoRrtOptions options =
        options_path.empty() ? planning::AoRrtOptions() : planning::aorrtOptionsFromJson(io::readJsonFile(options_path));
    if (!time_limit.empty()) options.time_limit = parseNumber("--time-limit", time_limit);
    if (!seed.empty()) options.seed = parseCount("--seed", seed, UINT64_MAX);
    if (!max_iterations.empty())
      planning::setIterationBudget(
          options, static_cast<std::int64_t>(parseCount("--max-iterations", max_iterations, INT64_MAX)),
          !time_limit.empty());
    if (!threads.empty()) options.threads = static_cast<int>(parseCount("--threads", threads, 256));
    if (!risk_weight.empty()) options.risk_weight = parseNumber("--risk-weight", risk_weight);
    options.validate();
    const double budget = risk_budget.empty() ? planning::kDefaultRiskBudget
                                              : planning::checkedRiskBudget(parseNumber("--risk-budget", risk_budget),
                                                                            "--risk-budget");
    const io::ScenarioData s = io::readScenarioJson(scenario);
    const io::ConformalData m = io::parseConformal(io::readJsonFile(conformal), conformal);
    if (serve) return serveRequests(s, dynamics::RoverModel(dynamics::loadModelFile(model)), m, options, budget);
    planning::PlanningProblem problem(dynamics::RoverModel(dynamics::loadModelFile(model)),
                                      risk::ObstacleField(s.obstacles, s.robot_radius), s.workspace, s.start, s.goal,
                                      s.goal_tolerance_position, s.goal_tolerance_heading, m.grid);
    planning::AoRrtPlanner planner(problem, options);
    const planning::AoRrtResult r = planner.plan();
    const planning::TrackingSpread spread = io::trackingSpread(m);
    nlohmann::json doc = io::trajectoryJson(s.name, problem, r, options, &spread);
    const planning::BudgetVerdict verdict = io::judgeBudget(doc, r, options, budget);
    io::writeFileAtomic(out, doc.dump(1) + "\n");
    std::cout << s.name << ": " << doc["status"].get<std::string>();
    if (r.has_solution)
      std::cout << ", cost " << r.cost << ", " << r.controls.rows() << " edges, collision probability "
                << doc["metrics"]["collision_probability"].get<double>();
    std::cout << ", " << r.stats.iterations << " iterations in " << r.timings.total_s << " s -> " << out << "\n";
    return verdict.within ? 0 : 3;
  } catch (const std::invalid_argument& e) {  // every reader and validator reports bad input this way
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  } catch (const nlohmann::json::exception& e) {  // a JSON shape no validator foresaw: still the input's fault
    std::cerr << "error: malformed JSON input: " << e.what() << "\n";
    return 2;
  } catch (const std::bad_alloc&) {
    std::cerr << "error: out of memory (a smaller max_nodes or iteration budget bounds the tree)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return 1;
  }
}
