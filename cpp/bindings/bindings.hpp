// One bind_<unit>(module&) per bound unit; module.cpp calls them in
// dependency order.
#pragma once

#include <pybind11/pybind11.h>

namespace riskplan::bindings {
void bind_geometry(pybind11::module_& m);
void bind_risk(pybind11::module_& m);
void bind_collision(pybind11::module_& m);
void bind_dynamics(pybind11::module_& m);
void bind_control(pybind11::module_& m);
void bind_planning(pybind11::module_& m);
void bind_collision_probability(pybind11::module_& m);
void bind_ompl(pybind11::module_& m);
void bind_io(pybind11::module_& m);
}  // namespace riskplan::bindings
