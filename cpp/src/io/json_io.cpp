#include "riskplan/io/json_io.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>
#endif

#include "riskplan/base/json_file.hpp"
#include "riskplan/planning/stage_metrics.hpp"

namespace riskplan::io {
namespace {

[[noreturn]] void fail(const std::string& source, const std::string& key, const std::string& problem) {
  throw std::invalid_argument(source + ": " + (key.empty() ? "" : key + ": ") + problem);
}

double number(const nlohmann::json& j, const std::string& src, const std::string& key, bool positive = false) {
  if (!j.is_number() || j.is_boolean()) fail(src, key, "expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(src, key, "must be finite");
  if (positive && v <= 0.0) fail(src, key, "must be > 0");
  return v;
}

Eigen::VectorXd vec(const nlohmann::json& j, const std::string& src, const std::string& key, int n) {
  if (!j.is_array()) fail(src, key, "expected a list of " + std::to_string(n) + " numbers");
  if (static_cast<int>(j.size()) != n)
    fail(src, key, "expected " + std::to_string(n) + " numbers, got " + std::to_string(j.size()));
  Eigen::VectorXd v(n);
  for (int i = 0; i < n; ++i) v[i] = number(j[i], src, key + "[" + std::to_string(i) + "]");
  return v;
}

void onlyKeys(const nlohmann::json& j, const std::string& src, const std::string& where,
              const std::set<std::string>& required, const std::set<std::string>& optional = {}) {
  if (!j.is_object()) fail(src, where, "expected a mapping");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!required.count(it.key()) && !optional.count(it.key()))
      fail(src, where.empty() ? it.key() : where + "." + it.key(), "unknown key");
  for (const auto& k : required)
    if (!j.contains(k)) fail(src, where.empty() ? k : where + "." + k, "missing required key");
}

std::string fmt(const char* format, double a, double b = 0.0, double c = 0.0, double d = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c, d);
  return buf;
}

/// The checks of the Python loader (riskplan.scenario.loader) that need the whole scenario, with its messages:
/// the rover fits, start and goal keep the rover disc inside the workspace and off every obstacle.
void checkScenario(const ScenarioData& s, const std::string& src) {
  const double r = s.robot_radius, width = s.workspace[0], height = s.workspace[1];
  if (2 * r >= s.workspace.minCoeff())
    fail(src, "robot.radius", fmt("the rover (%g m across) does not fit in the workspace", 2 * r));
  for (const auto& [key, state] : {std::pair<const char*, planning::State>{"start", s.start}, {"goal", s.goal}}) {
    const double x = state[0], y = state[1];
    if (!(r <= x && x <= width - r && r <= y && y <= height - r))
      fail(src, key, fmt("position (%g, %g) is outside the workspace: the rover centre must stay in ", x, y) +
                         fmt("[%g, %g] x [%g, %g] m", r, width - r, r, height - r));
    double worst = std::numeric_limits<double>::infinity();
    std::size_t hit = 0;
    for (std::size_t i = 0; i < s.obstacles.size(); ++i) {
      const double d = geometry::signedDistance(s.obstacles[i].shape, geometry::Vec2(x, y)) - r;
      if (d < worst) worst = d, hit = i;
    }
    if (worst <= 0.0)
      fail(src, key, fmt("position (%g, %g) is in collision with ", x, y) + "obstacles[" + std::to_string(hit) +
                         "] " + fmt("(rover disc overlaps it by %.3g m)", -worst));
  }
}

}  // namespace

nlohmann::json readJsonFile(const std::string& path) { return base::readJsonFile(path); }

void writeFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".partial";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::invalid_argument(path + ": cannot write: " + std::strerror(errno));
  bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size() && std::fflush(f) == 0;
#if defined(__unix__) || defined(__APPLE__)
  ok = ok && ::fsync(::fileno(f)) == 0;
#endif
  const int err = errno;
  ok = (std::fclose(f) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int why = ok ? errno : err;
    std::remove(tmp.c_str());
    throw std::invalid_argument(path + ": cannot write: " + std::strerror(why));
  }
}

ScenarioData parseScenario(const nlohmann::json& d, const std::string& src) {
  onlyKeys(d, src, "", {"name", "workspace", "robot", "start", "goal", "goal_tolerance", "obstacles"}, {"description"});
  ScenarioData s;
  if (!d["name"].is_string()) fail(src, "name", "expected a string");
  s.name = d["name"].get<std::string>();
  s.workspace = vec(d["workspace"], src, "workspace", 2);
  for (int i = 0; i < 2; ++i)
    if (s.workspace[i] <= 0.0)
      fail(src, "workspace[" + std::to_string(i) + "]", fmt("must be > 0, got %g", s.workspace[i]));
  onlyKeys(d["robot"], src, "robot", {"radius"});
  s.robot_radius = number(d["robot"]["radius"], src, "robot.radius", true);
  s.start = vec(d["start"], src, "start", 5);
  s.goal = vec(d["goal"], src, "goal", 5);
  onlyKeys(d["goal_tolerance"], src, "goal_tolerance", {"position"}, {"heading"});
  s.goal_tolerance_position = number(d["goal_tolerance"]["position"], src, "goal_tolerance.position", true);
  if (d["goal_tolerance"].contains("heading"))
    s.goal_tolerance_heading = number(d["goal_tolerance"]["heading"], src, "goal_tolerance.heading", true);
  if (!d["obstacles"].is_array()) fail(src, "obstacles", "expected a list");
  for (std::size_t i = 0; i < d["obstacles"].size(); ++i) {
    const auto& o = d["obstacles"][i];
    const std::string key = "obstacles[" + std::to_string(i) + "]";
    const bool circle = o.is_object() && o.contains("circle");
    onlyKeys(o, src, key, {circle ? "circle" : "polygon", "sigma"}, {"kind"});
    const double sigma = number(o["sigma"], src, key + ".sigma", true);
    if (o.contains("kind")) {  // what the obstacle stands for; every kind is planned around alike
      const auto& kind = o["kind"];
      if (!kind.is_string() || (kind.get<std::string>() != "rock" && kind.get<std::string>() != "unknown"))
        fail(src, key + ".kind",
             "expected one of rock, unknown, got " + (kind.is_string() ? "'" + kind.get<std::string>() + "'" : kind.dump()));
    }
    try {
      if (circle) {
        onlyKeys(o["circle"], src, key + ".circle", {"center", "radius"});
        s.obstacles.push_back({geometry::Circle(vec(o["circle"]["center"], src, key + ".circle.center", 2),
                                                number(o["circle"]["radius"], src, key + ".circle.radius", true)),
                               sigma});
      } else {
        std::vector<geometry::Vec2> v;
        if (!o["polygon"].is_array()) fail(src, key + ".polygon", "expected a list of [x, y] vertices");
        for (std::size_t j = 0; j < o["polygon"].size(); ++j)
          v.push_back(vec(o["polygon"][j], src, key + ".polygon[" + std::to_string(j) + "]", 2));
        s.obstacles.push_back({geometry::ConvexPolygon(v), sigma});
      }
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      if (what.rfind(src, 0) == 0) throw;
      fail(src, key, what);
    }
  }
  checkScenario(s, src);
  return s;
}

ScenarioData readScenarioJson(const std::string& path) { return parseScenario(readJsonFile(path), path); }

namespace {

long integer(const nlohmann::json& j, const std::string& src, const std::string& key, long lo, long hi) {
  if (!j.is_number_integer()) fail(src, key, "expected an integer");
  if (j.is_number_unsigned() ? j.get<unsigned long long>() > static_cast<unsigned long long>(hi)
                             : (j.get<long long>() < lo || j.get<long long>() > hi))
    fail(src, key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<long>(j.get<long long>());
}

Eigen::Vector2d interval(const nlohmann::json& j, const std::string& src, const std::string& key) {
  const Eigen::VectorXd v = vec(j, src, key, 2);
  if (!(v[0] <= v[1])) fail(src, key, "expected [min, max] with min <= max");
  return v;
}

}  // namespace

ConformalData parseConformal(const nlohmann::json& d, const std::string& src) {
  onlyKeys(d, src, "", {"format", "confidence", "linear", "angular", "grid", "n_calibration"},
           {"center", "resolution", "coverage", "sustained"});
  if (!d["format"].is_string() || d["format"].get<std::string>() != "riskplan.conformal/1")
    fail(src, "format", "expected \"riskplan.conformal/1\"");
  ConformalData c;
  c.confidence = number(d["confidence"], src, "confidence");
  if (!(c.confidence > 0.0 && c.confidence < 1.0)) fail(src, "confidence", "must be in (0, 1)");
  c.linear = interval(d["linear"], src, "linear");
  c.angular = interval(d["angular"], src, "angular");
  if (d.contains("center")) c.center = vec(d["center"], src, "center", 2);
  c.n_calibration = integer(d["n_calibration"], src, "n_calibration", 1, 1L << 40);
  const auto& g = d["grid"];
  if (!g.is_array() || g.empty()) fail(src, "grid", "expected a non-empty list of [l, e] pairs");
  if (d.contains("resolution")) {
    const auto& r = d["resolution"];
    if (!r.is_array() || r.size() != 2) fail(src, "resolution", "expected [n_linear, n_angular]");
    c.n_linear = static_cast<int>(integer(r[0], src, "resolution[0]", 1, kMaxConformalResolution));
    c.n_angular = static_cast<int>(integer(r[1], src, "resolution[1]", 1, kMaxConformalResolution));
  } else {
    if (g.size() > static_cast<std::size_t>(kMaxConformalResolution)) fail(src, "grid", "too many points");
    c.n_linear = static_cast<int>(g.size()), c.n_angular = 1;
  }
  const std::size_t M = static_cast<std::size_t>(c.n_linear) * static_cast<std::size_t>(c.n_angular);
  if (g.size() != M)
    fail(src, "grid", "expected " + std::to_string(M) + " points (resolution " + std::to_string(c.n_linear) + " x " +
                          std::to_string(c.n_angular) + "), got " + std::to_string(g.size()));
  c.grid.resize(2, static_cast<Eigen::Index>(M));
  const double tol_l = 1e-9 * std::max(1.0, c.linear.cwiseAbs().maxCoeff());
  const double tol_e = 1e-9 * std::max(1.0, c.angular.cwiseAbs().maxCoeff());
  for (std::size_t i = 0; i < M; ++i) {
    const std::string key = "grid[" + std::to_string(i) + "]";
    const Eigen::VectorXd w = vec(g[i], src, key, 2);
    if (w[0] < c.linear[0] - tol_l || w[0] > c.linear[1] + tol_l || w[1] < c.angular[0] - tol_e ||
        w[1] > c.angular[1] + tol_e)
      fail(src, key, "outside the box linear x angular");
    c.grid.col(static_cast<Eigen::Index>(i)) = w;
  }
  if (d.contains("sustained")) {
    const auto& sv = d["sustained"];
    onlyKeys(sv, src, "sustained", {"window_s", "n_windows", "linear", "angular"});
    ConformalData::Sustained s;
    s.window_s = number(sv["window_s"], src, "sustained.window_s");
    if (!(s.window_s > 0.0)) fail(src, "sustained.window_s", "must be > 0 s");
    s.n_windows = integer(sv["n_windows"], src, "sustained.n_windows", 1, 1L << 40);
    s.linear = interval(sv["linear"], src, "sustained.linear");
    s.angular = interval(sv["angular"], src, "sustained.angular");
    c.sustained = s;
  }
  return c;
}

planning::TrackingSpread trackingSpread(const ConformalData& c) {
  planning::TrackingSpread t;
  t.center = c.center;
  t.confidence = c.confidence;
  t.n_linear = c.n_linear;
  t.n_angular = c.n_angular;
  t.linear = c.sustained ? c.sustained->linear : c.linear;
  t.angular = c.sustained ? c.sustained->angular : c.angular;
  t.window_s = c.sustained ? c.sustained->window_s : 0.0;
  return t;
}

planning::Disturbances readConformalGrid(const std::string& path) { return parseConformal(readJsonFile(path), path).grid; }

nlohmann::json trajectoryMetrics(const planning::PlanningProblem& problem, const planning::AoRrtResult& r,
                                 const planning::AoRrtOptions& o, const planning::TrackingSpread* spread) {
  // the search tracked every edge at its own alpha and gains, the scale stageMetrics reports; a risk-neutral
  // search skips the ensemble, so its plan is scored after the fact
  const Eigen::VectorXd* edge_cvar = o.risk_weight > 0.0 ? &r.edge_cvar : nullptr;
  const planning::StageMetrics s =
      planning::stageMetrics(problem, r.states, r.controls, r.substeps, r.durations, r.dense, o, edge_cvar, spread);
  const planning::TrajectoryMetrics& t = s.trajectory;
  nlohmann::json m;
  m["joint_collision_risk"] = t.joint_collision_risk;
  m["control_cost"] = t.control_cost;
  m["min_clearance"] = std::isfinite(t.min_clearance) ? nlohmann::json(t.min_clearance) : nlohmann::json(nullptr);
  m["plan_time_s"] = r.timings.total_s;
  m["duration_s"] = t.duration_s;
  m["knots"] = t.knots;
  m["cvar_sum"] = s.cvar_sum;
  m["cvar_alpha"] = s.cvar_alpha;
  m["cost"] = r.cost;
  if (s.has_collision_probability) {
    m["collision_probability"] = s.collision_probability;
    m["collision_probability_worst"] = s.collision_probability_worst;
  }
  return m;
}

nlohmann::json trajectoryJson(const std::string& name, const planning::PlanningProblem& problem,
                              const planning::AoRrtResult& r,
                              const planning::AoRrtOptions& o, const planning::TrackingSpread* spread) {
  auto rows = [](const auto& M) {
    nlohmann::json out = nlohmann::json::array();
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      nlohmann::json row = nlohmann::json::array();
      for (Eigen::Index j = 0; j < M.cols(); ++j) row.push_back(M(i, j));
      out.push_back(row);
    }
    return out;
  };
  nlohmann::json doc;
  doc["format"] = "riskplan.trajectory/1";
  doc["scenario"] = name;
  doc["status"] = planning::toString(r.status);
  doc["states"] = rows(r.states);
  doc["controls"] = rows(r.controls);
  doc["durations"] = std::vector<double>(r.durations.data(), r.durations.data() + r.durations.size());
  doc["substeps"] = std::vector<int>(r.substeps.data(), r.substeps.data() + r.substeps.size());
  doc["dense"] = rows(r.dense);
  doc["edge_cvar"] = std::vector<double>(r.edge_cvar.data(), r.edge_cvar.data() + r.edge_cvar.size());
  nlohmann::json metrics = r.has_solution ? trajectoryMetrics(problem, r, o, spread) : nlohmann::json::object();
  doc["metrics"] = metrics;
  doc["stages"]["aorrt"]["metrics"] = metrics;
  doc["stages"]["aorrt"]["status"] = planning::toString(r.status);
  doc["stages"]["aorrt"]["options"] = toJson(o);
  doc["stages"]["aorrt"]["stats"] = {{"iterations", r.stats.iterations}, {"nodes", r.stats.nodes},
                                     {"ensemble_rollouts", r.stats.ensemble_rollouts}};
  return doc;
}

planning::PlanningProblem planningProblem(const ScenarioData& s, const dynamics::RoverModel& model,
                                          const ConformalData& conformal) {
  return planning::PlanningProblem(model, risk::ObstacleField(s.obstacles, s.robot_radius), s.workspace, s.start,
                                   s.goal, s.goal_tolerance_position, s.goal_tolerance_heading, conformal.grid);
}

planning::BudgetVerdict judgeBudget(nlohmann::json& doc, const planning::AoRrtResult& plan,
                                    const planning::AoRrtOptions& options, double budget) {
  const double p = plan.has_solution ? doc.at("metrics").at("collision_probability").get<double>() : 0.0;
  const bool timed_out = plan.timings.total_s >= 0.99 * options.time_limit;
  const planning::BudgetVerdict v =
      planning::budgetVerdict(doc.at("status").get<std::string>(), plan.has_solution, p, budget, timed_out);
  doc["risk_budget"] = budget;
  doc["status"] = v.status;
  doc["nav2_error_code"] = static_cast<int>(v.nav2);
  doc["nav2_error"] = planning::toString(v.nav2);
  return v;
}

}  // namespace riskplan::io
