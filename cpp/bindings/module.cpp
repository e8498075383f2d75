#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() =
      "riskplan C++ core: geometry, risk fields, collision checking, rover dynamics, control (gains, effort, "
      "metrics), planning (AO-RRT, path scoring, collision probability), OMPL peers, file validators";
  riskplan::bindings::bind_geometry(m);
  riskplan::bindings::bind_risk(m);
  riskplan::bindings::bind_collision(m);
  riskplan::bindings::bind_dynamics(m);
  riskplan::bindings::bind_control(m);
  riskplan::bindings::bind_planning(m);
  riskplan::bindings::bind_collision_probability(m);
  riskplan::bindings::bind_ompl(m);
  riskplan::bindings::bind_io(m);
}
