#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "bindings.hpp"
#include "options_binding.hpp"
#include "riskplan/dynamics/rover_model.hpp"

namespace py = pybind11;
using namespace riskplan::dynamics;

namespace riskplan::bindings {

void bind_dynamics(py::module_& m) {
  // RoverParams: properties, keyword constructor, field table and __repr__
  // all generated from RISKPLAN_ROVER_PARAMS_FIELDS.
  py::class_<RoverParams> params(m, "RoverParams",
                                 "Rover parameters (one definition, shared with C++). Keyword constructor; "
                                 "see RoverParams.fields() for units and meaning.");
  RISKPLAN_BIND_OPTIONS(params, RoverParams, RISKPLAN_ROVER_PARAMS_FIELDS, roverParamsFromJson);

  py::class_<ResidualNetwork>(m, "ResidualNetwork", "The learned residual Phi(v) (Eigen forward pass).")
      .def_static("zero", &ResidualNetwork::zero)
      .def("phi", &ResidualNetwork::phi, py::arg("v"), "Phi(v), 2x2, for v = [v_x, omega].")
      .def("residual", &ResidualNetwork::residual, py::arg("v"), py::arg("u"), "Phi(v) u (m/s^2, rad/s^2).")
      .def("lipschitz_bound", &ResidualNetwork::lipschitzBound)
      .def_property_readonly("is_zero", &ResidualNetwork::isZero);

  py::class_<ModelFile>(m, "ModelFile", "A model file: rover parameters + residual network.")
      .def_readonly("rover", &ModelFile::rover)
      .def_readonly("residual", &ModelFile::residual)
      .def_readonly("stored_lipschitz_bound", &ModelFile::stored_lipschitz_bound);
  m.def("load_model_file", &loadModelFile, py::arg("path"), "Read and validate a model file (C++ reader).");
  m.def(
      "parse_model_json",
      [](const std::string& text) {
        nlohmann::json doc;
        try {
          doc = nlohmann::json::parse(text);
        } catch (const nlohmann::json::exception& e) {
          throw std::invalid_argument(std::string("model: not valid JSON: ") + e.what());
        }
        return parseModelDocument(doc);
      },
      py::arg("text"), "Validate a model document given as a JSON string (C++ reader).");

  using Traj = Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor>;
  py::class_<RoverModel>(m, "RoverModel", "Nominal + residual rover dynamics with RK4 (step params.dt).")
      .def(py::init<RoverParams, ResidualNetwork>(), py::arg("params"), py::arg("residual"))
      .def(py::init<const ModelFile&>(), py::arg("model_file"))
      .def_property_readonly("params", &RoverModel::params)
      .def("derivative", &RoverModel::derivative, py::arg("x"), py::arg("u"), py::arg("w"))
      .def("step", &RoverModel::step, py::arg("x"), py::arg("u"), py::arg("w"))
      .def("clip", &RoverModel::clip, py::arg("u"))
      .def("rollout", &RoverModel::rollout, py::arg("x0"), py::arg("u"), py::arg("n_steps"), py::arg("w"),
           "Held control u for n_steps RK4 steps under disturbance w; (n_steps + 1, 5).")
      .def(
          "rollout_controls",
          [](const RoverModel& model, const State& x0, const Eigen::Ref<const Eigen::MatrixX2d>& controls,
             const Eigen::Ref<const Eigen::MatrixX2d>& disturbances) {
            // controls (n, 2) applied one per step; disturbances (M, 2); returns (M, n + 1, 5) flattened to (M*(n+1), 5)
            requireFinite("rollout_controls: x0", x0);
            requireFinite("rollout_controls: controls", controls);
            requireFinite("rollout_controls: disturbances", disturbances);
            const Eigen::Index n = controls.rows(), M = disturbances.rows();
            Traj out(M * (n + 1), 5);
            py::gil_scoped_release release;
            for (Eigen::Index m = 0; m < M; ++m) {
              State x = x0;
              const Disturbance w = disturbances.row(m).transpose();
              out.row(m * (n + 1)) = x.transpose();
              for (Eigen::Index i = 0; i < n; ++i) {
                x = model.step(x, controls.row(i).transpose(), w);
                out.row(m * (n + 1) + i + 1) = x.transpose();
              }
            }
            if (!out.allFinite()) throw std::invalid_argument("rollout_controls: the rollout diverged (non-finite states)");
            return out;
          },
          py::arg("x0"), py::arg("controls"), py::arg("disturbances"),
          "One control per step (n, 2), one rollout per disturbance (M, 2): rows of (M * (n + 1), 5).");
}

}  // namespace riskplan::bindings
