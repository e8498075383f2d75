#include "riskplan/io/json_io.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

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

}  // namespace

nlohmann::json readJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::invalid_argument(path + ": not valid JSON: " + e.what());
  }
}

ScenarioData parseScenario(const nlohmann::json& d, const std::string& src) {
  onlyKeys(d, src, "", {"name", "workspace", "robot", "start", "goal", "goal_tolerance", "obstacles"}, {"description"});
  ScenarioData s;
  if (!d["name"].is_string()) fail(src, "name", "expected a string");
  s.name = d["name"].get<std::string>();
  s.workspace = vec(d["workspace"], src, "workspace", 2);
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
    onlyKeys(o, src, key, {circle ? "circle" : "polygon", "sigma"});
    const double sigma = number(o["sigma"], src, key + ".sigma", true);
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
  return s;
}

ScenarioData readScenarioJson(const std::string& path) { return parseScenario(readJsonFile(path), path); }

planning::Disturbances readConformalGrid(const std::string& path) {
  const auto doc = readJsonFile(path);
  if (!doc.is_object() || !doc.contains("grid") || !doc["grid"].is_array() || doc["grid"].empty())
    fail(path, "grid", "expected a non-empty list of [l, e] pairs");
  planning::Disturbances W(2, doc["grid"].size());
  for (std::size_t i = 0; i < doc["grid"].size(); ++i)
    W.col(i) = vec(doc["grid"][i], path, "grid[" + std::to_string(i) + "]", 2);
  return W;
}

nlohmann::json trajectoryMetrics(const risk::ObstacleField& field, const planning::PlanResult& r,
                                 const planning::AoRrtOptions& o) {
  nlohmann::json m;
  const Eigen::MatrixX2d knots = r.states.leftCols<2>();
  m["joint_collision_risk"] = field.trajectoryRisk(knots);
  double effort = 0.0;
  for (Eigen::Index k = 0; k < r.controls.rows(); ++k)
    effort += (o.effort_weight_v * r.controls(k, 0) * r.controls(k, 0) +
               o.effort_weight_omega * r.controls(k, 1) * r.controls(k, 1)) * r.durations[k];
  m["control_cost"] = effort;
  double clearance = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < r.dense.rows(); ++i)
    clearance = std::min(clearance, field.minClearance(r.dense.row(i).segment<2>(1).transpose()));
  m["min_clearance"] = std::isfinite(clearance) ? nlohmann::json(clearance) : nlohmann::json(nullptr);
  m["plan_time_s"] = r.timings.total_s;
  m["duration_s"] = r.durations.sum();
  m["knots"] = r.states.rows();
  m["cvar_sum"] = r.edge_cvar.sum();
  m["cost"] = r.cost;
  return m;
}

nlohmann::json trajectoryJson(const std::string& name, const risk::ObstacleField& field, const planning::PlanResult& r,
                              const planning::AoRrtOptions& o) {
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
  nlohmann::json metrics = r.has_solution ? trajectoryMetrics(field, r, o) : nlohmann::json::object();
  doc["metrics"] = metrics;
  doc["stages"]["aorrt"]["metrics"] = metrics;
  doc["stages"]["aorrt"]["status"] = planning::toString(r.status);
  doc["stages"]["aorrt"]["options"] = toJson(o);
  doc["stages"]["aorrt"]["stats"] = {{"iterations", r.stats.iterations}, {"nodes", r.stats.nodes},
                                     {"ensemble_rollouts", r.stats.ensemble_rollouts}};
  return doc;
}

}  // namespace riskplan::io
