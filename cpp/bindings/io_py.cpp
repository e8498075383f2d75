// Bindings of riskplan::io: the file validators shared with Python, so one
// rule checks each format in both languages.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>

#include "bindings.hpp"
#include "riskplan/io/json_io.hpp"

namespace py = pybind11;

namespace riskplan::bindings {

namespace {

nlohmann::json parseText(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(source + ": not valid JSON: " + e.what());
  }
}

}  // namespace

void bind_io(py::module_& m) {
  m.def(
      "parse_conformal_json",
      [](const std::string& text, const std::string& source) {
        const io::ConformalData c = io::parseConformal(parseText(text, source), source);
        py::dict out;
        out["confidence"] = c.confidence;
        out["linear"] = py::make_tuple(c.linear[0], c.linear[1]);
        out["angular"] = py::make_tuple(c.angular[0], c.angular[1]);
        out["center"] = py::make_tuple(c.center[0], c.center[1]);
        out["resolution"] = py::make_tuple(c.n_linear, c.n_angular);
        out["n_calibration"] = c.n_calibration;
        out["grid"] = Eigen::MatrixX2d(c.grid.transpose());
        if (c.sustained) {
          py::dict sv;
          sv["window_s"] = c.sustained->window_s;
          sv["n_windows"] = c.sustained->n_windows;
          sv["linear"] = py::make_tuple(c.sustained->linear[0], c.sustained->linear[1]);
          sv["angular"] = py::make_tuple(c.sustained->angular[0], c.sustained->angular[1]);
          out["sustained"] = sv;
        }
        return out;
      },
      py::arg("text"), py::arg("source"),
      "Validate a conformal-set document (JSON text) with the C++ reader's rules: format, confidence in (0, 1), "
      "finite ordered bounds, a grid of n_l * n_e points inside its box. Returns its fields (grid (M, 2)); "
      "raises ValueError naming the source and the key.");
  m.def(
      "tracking_spread_json",
      [](const std::string& text, const std::string& source) {
        return io::trackingSpread(io::parseConformal(parseText(text, source), source));
      },
      py::arg("text"), py::arg("source"),
      "The TrackingSpread of a conformal-set document (JSON text): its sustained set, else M's box (io::trackingSpread).");
  m.def(
      "check_scenario_json",
      [](const std::string& text, const std::string& source) {
        const io::ScenarioData s = io::parseScenario(parseText(text, source), source);
        return py::make_tuple(s.name, s.obstacles.size());
      },
      py::arg("text"), py::arg("source"),
      "Validate a scenario document (JSON text) with the on-board reader's rules (riskplan_plan); (name, number "
      "of obstacles), or ValueError naming the source and the key. tests/python/test_one_definition.py holds "
      "its messages equal to the Python loader's.");
}

}  // namespace riskplan::bindings
