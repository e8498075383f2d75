#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <stdexcept>
#include <string>

#include "bindings.hpp"
#include "riskplan/risk/risk_fields.hpp"

namespace py = pybind11;
using namespace riskplan::risk;
using riskplan::geometry::Vec2;

namespace riskplan::bindings {
namespace {

using Points = Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>;

// Applies a point-wise field to every row of an (N, 2) array, without the GIL.
template <class F>
Eigen::VectorXd mapRows(const Points& pts, F&& f) {
  Eigen::VectorXd out(pts.rows());
  py::gil_scoped_release release;
  for (Eigen::Index i = 0; i < pts.rows(); ++i) out[i] = f(Vec2(pts(i, 0), pts(i, 1)));
  return out;
}

}  // namespace

void bind_risk(py::module_& m) {
  py::class_<Obstacle>(m, "Obstacle", "A shape (Circle or ConvexPolygon) with boundary uncertainty sigma (m).")
      .def(py::init([](const riskplan::geometry::Circle& c, double sigma) { return Obstacle{c, sigma}; }),
           py::arg("shape"), py::arg("sigma"))
      .def(py::init([](const riskplan::geometry::ConvexPolygon& c, double sigma) { return Obstacle{c, sigma}; }),
           py::arg("shape"), py::arg("sigma"))
      .def_readonly("sigma", &Obstacle::sigma);

  m.def("inverse_normal_cdf", &inverseNormalCdf, py::arg("p"), "Phi^{-1}(p) for p in (0, 1).");
  m.def("cvar_kappa", &cvarKappa, py::arg("alpha"), "kappa(alpha) = phi(Phi^{-1}(1 - alpha)) / alpha.");

  py::class_<ObstacleField>(m, "ObstacleField",
                            "Obstacles seen by a rover disc of radius robot_radius (m). "
                            "Point queries take an (N, 2) array of positions (m).")
      .def(py::init<std::vector<Obstacle>, double>(), py::arg("obstacles"), py::arg("robot_radius"))
      .def_property_readonly("robot_radius", &ObstacleField::robotRadius)
      .def("__len__", &ObstacleField::size)
      .def(
          "clearances",
          [](const ObstacleField& f, const Points& pts) {
            Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> out(pts.rows(), f.size());
            py::gil_scoped_release release;
            for (Eigen::Index i = 0; i < pts.rows(); ++i)
              for (std::size_t j = 0; j < f.size(); ++j) out(i, j) = f.clearance(j, Vec2(pts(i, 0), pts(i, 1)));
            return out;
          },
          py::arg("points"), "d_i(p) = sdf_i(p) - r for every point and obstacle, shape (N, n) (m).")
      .def(
          "min_clearance", [](const ObstacleField& f, const Points& pts) {
            return mapRows(pts, [&](const Vec2& p) { return f.minClearance(p); });
          },
          py::arg("points"), "min_i d_i(p), shape (N,) (m); +inf with no obstacles.")
      .def(
          "risk_map", [](const ObstacleField& f, const Points& pts) {
            return mapRows(pts, [&](const Vec2& p) { return f.riskMap(p); });
          },
          py::arg("points"), "RiskMap(p) = 1 - prod_i (1 - r_i(p)), shape (N,).")
      .def(
          "risk_sdf",
          [](const ObstacleField& f, const Points& pts, double alpha) {
            const double kappa = cvarKappa(alpha);
            return mapRows(pts, [&](const Vec2& p) { return f.riskSdfWithKappa(p, kappa); });
          },
          py::arg("points"), py::arg("alpha"), "RiskSDF(p) = min_i (d_i(p) - kappa(alpha) sigma_i), shape (N,) (m).")
      .def(
          "trajectory_risk",
          [](const ObstacleField& f, const Points& knots) {
            Eigen::MatrixX2d k = knots;
            return f.trajectoryRisk(k);
          },
          py::arg("knots"), "R_traj = 1 - prod_{k=1..K} (1 - RiskMap(p_k)) over knot positions (K+1, 2).");
}

}  // namespace riskplan::bindings
