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
#include <algorithm>
#include <iostream>
#include <map>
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

/// The command line: each flag's value by name ("--seed" -> "3"), and --serve.
struct Flags {
  std::map<std::string, std::string> values;
  bool serve = false;
  bool help = false;
  std::string get(const std::string& flag) const {
    const auto it = values.find(flag);
    return it == values.end() ? std::string() : it->second;
  }
  bool given(const std::string& flag) const { return values.count(flag) > 0; }
};

/// The flags, or the usage error that ends the run (empty when they parse).
std::string parseFlags(int argc, char** argv, Flags& flags) {
  static const char* known[] = {"--scenario", "--model",          "--conformal", "--options",     "--out",
                                "--time-limit", "--seed",         "--risk-weight", "--max-iterations",
                                "--threads",    "--risk-budget"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      flags.help = true;
      return "";
    }
    if (a == "--serve") {
      flags.serve = true;
      continue;
    }
    if (std::find(std::begin(known), std::end(known), a) == std::end(known)) return "unknown option " + a;
    if (i + 1 >= argc) return "missing value after " + a;
    flags.values[a] = argv[++i];
  }
  for (const char* required : {"--scenario", "--model", "--conformal"})
    if (flags.get(required).empty())
      return flags.serve ? "--scenario, --model and --conformal are required"
                         : "--scenario, --model, --conformal and --out are required";
  if (!flags.serve && flags.get("--out").empty()) return "--scenario, --model, --conformal and --out are required";
  return "";
}

/// AO-RRT's options: the --options file, then the flags over it (a bad flag is reported before any file is read).
planning::AoRrtOptions optionsOf(const Flags& f) {
  planning::AoRrtOptions options = f.given("--options")
                                       ? planning::aorrtOptionsFromJson(io::readJsonFile(f.get("--options")))
                                       : planning::AoRrtOptions();
  if (f.given("--time-limit")) options.time_limit = parseNumber("--time-limit", f.get("--time-limit"));
  if (f.given("--seed")) options.seed = parseCount("--seed", f.get("--seed"), UINT64_MAX);
  if (f.given("--max-iterations"))
    planning::setIterationBudget(
        options, static_cast<std::int64_t>(parseCount("--max-iterations", f.get("--max-iterations"), INT64_MAX)),
        f.given("--time-limit"));
  if (f.given("--threads")) options.threads = static_cast<int>(parseCount("--threads", f.get("--threads"), 256));
  if (f.given("--risk-weight")) options.risk_weight = parseNumber("--risk-weight", f.get("--risk-weight"));
  options.validate();
  return options;
}

/// One plan, judged by the risk budget and written to --out; the exit status (0 within the budget, else 3).
int planOnce(const Flags& f, const io::ScenarioData& s, const dynamics::RoverModel& model, const io::ConformalData& m,
             const planning::AoRrtOptions& options, double budget) {
  const planning::PlanningProblem problem = io::planningProblem(s, model, m);
  planning::AoRrtPlanner planner(problem, options);
  const planning::AoRrtResult r = planner.plan();
  const planning::TrackingSpread spread = io::trackingSpread(m);
  nlohmann::json doc = io::trajectoryJson(s.name, problem, r, options, &spread);
  const planning::BudgetVerdict verdict = io::judgeBudget(doc, r, options, budget);
  const std::string out = f.get("--out");
  io::writeFileAtomic(out, doc.dump(1) + "\n");
  std::cout << s.name << ": " << doc["status"].get<std::string>();
  if (r.has_solution)
    std::cout << ", cost " << r.cost << ", " << r.controls.rows() << " edges, collision probability "
              << doc["metrics"]["collision_probability"].get<double>();
  std::cout << ", " << r.stats.iterations << " iterations in " << r.timings.total_s << " s -> " << out << "\n";
  return verdict.within ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags;
  const std::string problem = parseFlags(argc, argv, flags);
  if (flags.help) {
    std::cout << kUsage;
    return 0;
  }
  if (!problem.empty()) return usage(problem);
  try {
    const planning::AoRrtOptions options = optionsOf(flags);
    const double budget = flags.given("--risk-budget")
                              ? planning::checkedRiskBudget(parseNumber("--risk-budget", flags.get("--risk-budget")),
                                                            "--risk-budget")
                              : planning::kDefaultRiskBudget;
    const io::ScenarioData s = io::readScenarioJson(flags.get("--scenario"));
    const io::ConformalData m = io::parseConformal(io::readJsonFile(flags.get("--conformal")), flags.get("--conformal"));
    const dynamics::RoverModel model(dynamics::loadModelFile(flags.get("--model")));
    if (flags.serve) return serveRequests(s, model, m, options, budget);
    return planOnce(flags, s, model, m, options, budget);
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
