#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "riskplan/geometry/shapes.hpp"

namespace py = pybind11;
using namespace riskplan::geometry;

namespace riskplan::bindings {

void bind_geometry(py::module_& m) {
  py::class_<Circle>(m, "Circle", "A disc: centre (m) and radius (m).")
      .def(py::init<const Vec2&, double>(), py::arg("center"), py::arg("radius"))
      .def_property_readonly("center", &Circle::center)
      .def_property_readonly("radius", &Circle::radius)
      .def("signed_distance", [](const Circle& c, const Vec2& p) { return c.signedDistance(p); }, py::arg("p"));

  py::class_<ConvexPolygon>(m, "ConvexPolygon", "A convex polygon; vertices stored counter-clockwise (m).")
      .def(py::init<std::vector<Vec2>>(), py::arg("vertices"))
      .def_property_readonly("vertices", &ConvexPolygon::vertices)
      .def("signed_distance", [](const ConvexPolygon& c, const Vec2& p) { return c.signedDistance(p); },
           py::arg("p"));

  m.def("convex_polygon_problem", &convexPolygonProblem, py::arg("vertices"),
        "Empty string when the vertices form a valid convex polygon, else the reason.");
}

}  // namespace riskplan::bindings
