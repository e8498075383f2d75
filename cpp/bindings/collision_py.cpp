#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "riskplan/collision/footprint_checker.hpp"

namespace py = pybind11;
using riskplan::collision::FootprintChecker;
using riskplan::geometry::Vec2;

namespace riskplan::bindings {

void bind_collision(py::module_& m) {
  using Points = Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>;
  py::class_<FootprintChecker>(m, "FootprintChecker",
                               "FCL check of the rover disc against obstacles and workspace bounds.")
      .def(py::init<const riskplan::risk::ObstacleField&, const Eigen::Vector2d&>(), py::arg("field"),
           py::arg("workspace"))
      .def(
          "in_collision",
          [](const FootprintChecker& c, const Points& pts) {
            std::vector<bool> out(pts.rows());
            for (Eigen::Index i = 0; i < pts.rows(); ++i) out[i] = c.inCollision(Vec2(pts(i, 0), pts(i, 1)));
            return out;
          },
          py::arg("points"), "Per point (N, 2): does the disc touch an obstacle?")
      .def(
          "is_valid",
          [](const FootprintChecker& c, const Points& pts) {
            std::vector<bool> out(pts.rows());
            for (Eigen::Index i = 0; i < pts.rows(); ++i) out[i] = c.isValid(Vec2(pts(i, 0), pts(i, 1)));
            return out;
          },
          py::arg("points"), "Per point (N, 2): inside the workspace and collision-free?")
      .def("fcl_distance", &FootprintChecker::fclDistance, py::arg("obstacle"), py::arg("p"),
           "Unsigned FCL distance (m) between the disc at p and one obstacle.");
}

}  // namespace riskplan::bindings
