// Control: the gains and effort weights (one definition, ControlOptions), the
// angle convention, the tracking command, and the trajectory metrics.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "options_binding.hpp"
#include "riskplan/geometry/angles.hpp"
#include "riskplan/planning/control_options.hpp"
#include "riskplan/base/option_domain.hpp"
#include "riskplan/planning/tracking_controller.hpp"
#include "riskplan/planning/trajectory_metrics.hpp"

namespace py = pybind11;
using namespace riskplan::planning;

namespace riskplan::bindings {

void bind_control(py::module_& m) {
  py::class_<ControlOptions> control(
      m, "ControlOptions",
      "Kanayama tracking gains and effort weights: their one definition (keyword constructor; "
      "ControlOptions.fields() lists defaults, domains, units and meaning).");
  RISKPLAN_BIND_OPTIONS(control, ControlOptions, RISKPLAN_CONTROL_OPTIONS_FIELDS, controlOptionsFromJson);
  m.def("domain_problem", &base::domainProblem, py::arg("domain"), py::arg("value"),
        "'' when value lies in the interval domain ('[0, 1]', '(0, inf)', ...), else 'must be in <domain>, got "
        "<value>': the one domain check of every options table (C++ and Python).");

  m.def("wrap_angle", &geometry::wrapAngle, py::arg("a"), "a (rad) wrapped to (-pi, pi].");
  m.def(
      "control_effort",
      [](const ControlOptions& c, const Eigen::Ref<const Eigen::MatrixXd>& controls,
         const Eigen::Ref<const Eigen::VectorXd>& durations) {
        if (controls.cols() != 2 || controls.rows() != durations.size())
          throw std::invalid_argument("control_effort: need controls (K, 2) and durations (K,)");
        Eigen::VectorXd out(controls.rows());
        for (Eigen::Index k = 0; k < controls.rows(); ++k)
          out[k] = controlEffort(c, controls.row(k).transpose(), durations[k]);
        return out;
      },
      py::arg("control"), py::arg("controls"), py::arg("durations"),
      "(K,) effort of each held command: (R_v v^2 + R_omega omega^2) duration.");
  m.def(
      "kanayama_command",
      [](const ControlOptions& c, const Eigen::Vector3d& pose, const Eigen::Vector3d& ref, const Eigen::Vector2d& u_ff) {
        return kanayamaCommand(c, pose[0], pose[1], pose[2], ref[0], ref[1], ref[2], u_ff[0], u_ff[1]);
      },
      py::arg("control"), py::arg("pose"), py::arg("reference"), py::arg("u_ff"),
      "Tracking command (v, omega) for pose (x, y, theta) against reference pose, feed-forward u_ff (unclipped).");

  py::class_<TrajectoryMetrics>(m, "TrajectoryMetrics")
      .def_readonly("joint_collision_risk", &TrajectoryMetrics::joint_collision_risk)
      .def_readonly("control_cost", &TrajectoryMetrics::control_cost)
      .def_readonly("min_clearance", &TrajectoryMetrics::min_clearance)
      .def_readonly("duration_s", &TrajectoryMetrics::duration_s)
      .def_readonly("knots", &TrajectoryMetrics::knots);
  m.def("trajectory_metrics", &trajectoryMetrics, py::arg("field"), py::arg("states"), py::arg("controls"),
        py::arg("durations"), py::arg("dense"), py::arg("control"),
        "R_traj over knots 1..K, control cost, min clearance (inf with no obstacles), duration, knots.");
}

}  // namespace riskplan::bindings
