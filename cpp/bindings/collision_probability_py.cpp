// The collision probability of a tracked plan (planning/collision_probability.hpp)
// and the slip-adjusted feed-forward the Monte Carlo validation shares with it.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "riskplan/planning/chance.hpp"
#include "riskplan/planning/collision_probability.hpp"

namespace py = pybind11;
using namespace riskplan::planning;

namespace riskplan::bindings {

void bind_collision_probability(py::module_& m) {
  const TrackingSpread d;
  py::class_<TrackingSpread>(m, "TrackingSpread",
                             "Bound on the persistent disturbance w (per axis [lo, hi] at `confidence`) and the "
                             "quadrature resolution; from a conformal set by riskplan.dynamics.ConformalSet.tracking_spread().")
      .def(py::init([](const Eigen::Vector2d& center, const Eigen::Vector2d& linear, const Eigen::Vector2d& angular,
                       double confidence, int n_linear, int n_angular, double window_s) {
             TrackingSpread t{center, linear, angular, confidence, n_linear, n_angular, window_s};
             t.validate();
             return t;
           }),
           py::arg("center"), py::arg("linear"), py::arg("angular"), py::arg("confidence") = d.confidence,
           py::arg("n_linear") = d.n_linear, py::arg("n_angular") = d.n_angular, py::arg("window_s") = d.window_s)
      .def_readonly("center", &TrackingSpread::center, "c (m/s^2, rad/s^2)")
      .def_readonly("linear", &TrackingSpread::linear, "[lo, hi], m/s^2")
      .def_readonly("angular", &TrackingSpread::angular, "[lo, hi], rad/s^2")
      .def_readonly("confidence", &TrackingSpread::confidence)
      .def_readonly("n_linear", &TrackingSpread::n_linear)
      .def_readonly("n_angular", &TrackingSpread::n_angular)
      .def_readonly("window_s", &TrackingSpread::window_s, "s; 0 when the spread is M's whole box");

  py::class_<CollisionProbability>(m, "CollisionProbability")
      .def_readonly("probability", &CollisionProbability::probability)
      .def_readonly("worst", &CollisionProbability::worst)
      .def_readonly("nodes", &CollisionProbability::nodes, "(2, M) node disturbances (l, e)")
      .def_readonly("weights", &CollisionProbability::weights)
      .def_readonly("node_probability", &CollisionProbability::node_probability)
      .def_readonly("clearance", &CollisionProbability::clearance, "(M, obstacles) m");

  m.def("slip_adjusted_feedforward", &slipAdjustedFeedforward, py::arg("model"), py::arg("dense"),
        "(T, 2) feed-forward per dense row (T, 6): its (v_x, omega) over the learned steady-state gain.");
  m.def(
      "track_reference",
      [](const dynamics::RoverModel& model, const ControlOptions& control, const DenseTrajectory& dense,
         const Eigen::Vector2d& w) {
        if (dense.rows() < 2) throw std::invalid_argument("track_reference: expected at least 2 dense rows");
        return trackReference(model, control, dense, slipAdjustedFeedforward(model, dense), w);
      },
      py::arg("model"), py::arg("control"), py::arg("dense"), py::arg("w"),
      "(T, 5) closed-loop states at the dense rows under constant disturbance w, slip-adjusted feed-forward.");
  m.def(
      "collision_probability",
      [](const PlanningProblem& problem, const ControlOptions& control, const DenseTrajectory& dense,
         const TrackingSpread& spread) {
        py::gil_scoped_release release;
        return collisionProbability(problem, control, dense, spread);
      },
      py::arg("problem"), py::arg("control"), py::arg("dense"), py::arg("spread"),
      "P(collision) of a dense plan (T, 6) tracked under the spread (planning/collision_probability.hpp).");
  m.def(
      "nominal_risk",
      [](const risk::ObstacleField& field, const Eigen::MatrixXd& xy) {
        if (xy.cols() < 2) throw std::invalid_argument("nominal_risk: expected positions (N, >= 2) m");
        return nominalRisk(field, xy);
      },
      py::arg("field"), py::arg("xy"),
      "P_nom = 1 - prod_i Phi(c_i / sigma_i) of the positions (N, >= 2) m: the nominal boundary risk of a path, "
      "AO-RRT's chance constraint (planning/chance.hpp).");
}

}  // namespace riskplan::bindings
