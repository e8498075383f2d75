// JSON files for the on-board planner (no Python at run time):
//  - scenario: the same keys as the YAML scenario format (README), as JSON;
//    `riskplan check SCENARIO.yaml --write-json scenario.json` converts;
//  - conformal set: the file `riskplan model calibrate` writes (its "grid");
//  - trajectory: format "riskplan.trajectory/1" (README, "trajectory.json").
// Every problem throws std::invalid_argument naming the file and the key.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "riskplan/planning/aorrt.hpp"
#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::io {

struct ScenarioData {
  std::string name;
  Eigen::Vector2d workspace;
  double robot_radius = 0.0;
  planning::State start, goal;
  double goal_tolerance_position = 0.0;
  double goal_tolerance_heading = 0.0;  ///< 0: any heading
  std::vector<risk::Obstacle> obstacles;
};

ScenarioData readScenarioJson(const std::string& path);
ScenarioData parseScenario(const nlohmann::json& doc, const std::string& source);
/// The grid M, (2, M), from a conformal-set file.
planning::Disturbances readConformalGrid(const std::string& path);
nlohmann::json readJsonFile(const std::string& path);

/// Metrics of the paper, same definitions as python/riskplan/planning/metrics.py.
nlohmann::json trajectoryMetrics(const risk::ObstacleField& field, const planning::PlanResult& plan,
                                 const planning::AoRrtOptions& options);
/// The trajectory document (format riskplan.trajectory/1) of an AO-RRT plan.
nlohmann::json trajectoryJson(const std::string& scenario_name, const risk::ObstacleField& field,
                              const planning::PlanResult& plan, const planning::AoRrtOptions& options);

}  // namespace riskplan::io
