// JSON files for the on-board planner (no Python at run time):
//  - scenario: the same keys as the YAML scenario format (docs/scenarios.md), as JSON;
//    `riskplan check SCENARIO.yaml --write-json scenario.json` converts;
//  - conformal set: the file `riskplan model calibrate` writes (its "grid");
//  - trajectory: format "riskplan.trajectory/1" (python/riskplan/planning/trajectory_io.py).
// Every problem throws std::invalid_argument naming the file and the key.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "riskplan/planning/aorrt.hpp"
#include "riskplan/planning/risk_budget.hpp"
#include "riskplan/planning/collision_probability.hpp"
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

/// A validated conformal-set document (format "riskplan.conformal/1"), the one validator both languages use
/// (Python's riskplan.dynamics.conformal calls it through the bindings).
struct ConformalData {
  double confidence = 0.0;                     ///< 1 - delta, in (0, 1)
  Eigen::Vector2d linear, angular;             ///< [min, max] bounds, m/s^2 and rad/s^2
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  int n_linear = 0, n_angular = 0;             ///< grid resolution per axis
  long n_calibration = 0;
  planning::Disturbances grid;                 ///< (2, n_linear * n_angular), every point inside the box
  /// The sustained set (riskplan.dynamics.conformal): bounds on the means of the errors over window_s seconds.
  struct Sustained {
    double window_s = 0.0;                     ///< s
    long n_windows = 0;
    Eigen::Vector2d linear, angular;           ///< [min, max], m/s^2 and rad/s^2
  };
  std::optional<Sustained> sustained;          ///< absent in files calibrated before it existed
};
inline constexpr int kMaxConformalResolution = 64;  ///< per axis: M <= 4096 tracked rollouts per edge

ConformalData parseConformal(const nlohmann::json& doc, const std::string& source);
/// The tracking spread of planning::collisionProbability from a conformal set: its sustained set when it has one,
/// else (older files) the whole box of M, which overstates the spread. The quadrature grid is M's resolution.
planning::TrackingSpread trackingSpread(const ConformalData& conformal);

ScenarioData readScenarioJson(const std::string& path);
ScenarioData parseScenario(const nlohmann::json& doc, const std::string& source);
/// The grid M, (2, M), from a conformal-set file.
planning::Disturbances readConformalGrid(const std::string& path);
nlohmann::json readJsonFile(const std::string& path);
/// Write `content` to `path` atomically: a temporary file in the same folder, flushed and synced to disk, then
/// renamed over `path`. A reader sees the old file or the new one, never a part; on failure `path` is untouched
/// and std::invalid_argument names the path and the system's reason.
void writeFileAtomic(const std::string& path, const std::string& content);

/// The plan's metrics as JSON: planning::trajectoryMetrics (the one definition Python calls too), the plan time,
/// the search cost, and cvar_sum, the closed-loop CVaR of the tracked ensemble at cvar_alpha (the options'
/// alpha and gains; a risk-neutral plan is scored by planning::scorePath). With a tracking spread, also
/// collision_probability and collision_probability_worst (planning::collisionProbability at the options' gains).
nlohmann::json trajectoryMetrics(const planning::PlanningProblem& problem, const planning::AoRrtResult& plan,
                                 const planning::AoRrtOptions& options,
                                 const planning::TrackingSpread* spread = nullptr);
/// The trajectory document (format riskplan.trajectory/1) of an AO-RRT plan.
nlohmann::json trajectoryJson(const std::string& scenario_name, const planning::PlanningProblem& problem,
                              const planning::AoRrtResult& plan, const planning::AoRrtOptions& options,
                              const planning::TrackingSpread* spread = nullptr);

/// The planning problem of a scenario with a model and a set M: its obstacles, workspace, start, goal and
/// tolerances (the one C++ builder: riskplan_plan and its service; Python's is planning.build_problem).
planning::PlanningProblem planningProblem(const ScenarioData& scenario, const dynamics::RoverModel& model,
                                          const ConformalData& conformal);

/// The risk budget's verdict (planning::budgetVerdict) on the plan `plan` whose trajectory document `doc`
/// (trajectoryJson, with a tracking spread) carries its collision probability, written into `doc`:
/// "risk_budget", "status" (over_risk_budget when over), "nav2_error_code" (the number) and "nav2_error" (its
/// name). Without a plan, TIMEOUT when the search used its whole time limit, else NO_VALID_PATH (as nav2's
/// error codes in python/riskplan/ros/nav2.py).
planning::BudgetVerdict judgeBudget(nlohmann::json& doc, const planning::AoRrtResult& plan,
                                    const planning::AoRrtOptions& options, double budget);

}  // namespace riskplan::io
