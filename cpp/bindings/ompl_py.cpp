// OMPL peers: SST, RRT and AO-RRT itself through OMPL's control API.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "riskplan/ompl_bridge/ompl_problem.hpp"

namespace py = pybind11;
using namespace riskplan::planning;

namespace riskplan::bindings {

void bind_ompl(py::module_& m) {
  py::class_<ompl_bridge::OmplRun>(m, "OmplRun")
      .def_readonly("planner", &ompl_bridge::OmplRun::planner)
      .def_readonly("solved", &ompl_bridge::OmplRun::solved)
      .def_readonly("time_s", &ompl_bridge::OmplRun::time_s)
      .def_readonly("iterations", &ompl_bridge::OmplRun::iterations)
      .def_readonly("controls", &ompl_bridge::OmplRun::controls)
      .def_readonly("substeps", &ompl_bridge::OmplRun::substeps);
  m.def(
      "run_ompl_planner",
      [](const PlanningProblem& p, const AoRrtOptions& o, const std::string& planner, double time_limit,
         std::uint64_t seed, std::size_t max_iterations) {
        py::gil_scoped_release release;
        return ompl_bridge::runOmplPlanner(p, o, planner, time_limit, seed, max_iterations);
      },
      py::arg("problem"), py::arg("options"), py::arg("planner"), py::arg("time_limit"), py::arg("seed"),
      py::arg("max_iterations") = 0,
      "Plan through OMPL's control::SpaceInformation with 'aorrt', 'sst' or 'rrt' for at most time_limit s and,\n"
      "when max_iterations > 0, at most that many planner iterations.");
  m.def("ompl_version", &ompl_bridge::omplVersion, "The linked OMPL's version string (recorded in OMPL benchmark logs).");
}

}  // namespace riskplan::bindings
