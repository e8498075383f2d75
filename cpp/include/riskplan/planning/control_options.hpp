// How the rover executes a plan and what its control costs: the Kanayama
// tracking gains and the effort weights, in one struct. AO-RRT (through its
// options), path scoring, OMPL's cost and the trajectory metrics read it here;
// SCP, Ipopt and the Monte Carlo validation read its defaults through the
// bindings (riskplan._core.ControlOptions), so the numbers are written once.
#pragma once

#include <Eigen/Core>

namespace riskplan::planning {

/// The default values, written once.
namespace control_defaults {
inline constexpr double kKx = 2.0;                ///< 1/s, along-track gain
inline constexpr double kKy = 6.0;                ///< 1/m^2, cross-track gain
inline constexpr double kKtheta = 4.9;            ///< 1/m, heading gain (2 sqrt(k_y): critically damped)
inline constexpr double kEffortWeightV = 1.0;     ///< R_v, s/m^2: effort weight of v_cmd^2 per second
inline constexpr double kEffortWeightOmega = 0.1; ///< R_omega, s/rad^2: effort weight of omega_cmd^2 per second
}  // namespace control_defaults

/// Gains of the Kanayama tracking controller (tracking_controller.hpp).
struct TrackingGains {
  double k_x = control_defaults::kKx;          ///< 1/s, along-track gain
  double k_y = control_defaults::kKy;          ///< 1/m^2, cross-track gain
  double k_theta = control_defaults::kKtheta;  ///< 1/m, heading gain
};

struct ControlOptions {
  double k_x = control_defaults::kKx;
  double k_y = control_defaults::kKy;
  double k_theta = control_defaults::kKtheta;
  double effort_weight_v = control_defaults::kEffortWeightV;
  double effort_weight_omega = control_defaults::kEffortWeightOmega;

  TrackingGains gains() const { return {k_x, k_y, k_theta}; }
};

/// Effort rate of command u = (v_cmd, omega_cmd): R_v v_cmd^2 + R_omega omega_cmd^2 (per second).
inline double effortRate(const ControlOptions& c, const Eigen::Vector2d& u) {
  return c.effort_weight_v * u[0] * u[0] + c.effort_weight_omega * u[1] * u[1];
}

/// Effort of command u held for `duration` s: (R_v v_cmd^2 + R_omega omega_cmd^2) duration. The paper's
/// control cost is its sum over the edges; riskplan.planning.control.control_effort is the Python twin.
inline double controlEffort(const ControlOptions& c, const Eigen::Vector2d& u, double duration) {
  return effortRate(c, u) * duration;
}

}  // namespace riskplan::planning
