#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include <nlohmann/json.hpp>
#include <optional>

#include "bindings.hpp"
#include "options_binding.hpp"
#include "riskplan/planning/aorrt.hpp"
#include "riskplan/planning/path_score.hpp"
#include "riskplan/planning/risk_budget.hpp"
#include "riskplan/planning/stage_metrics.hpp"
#include "riskplan/risk/cvar.hpp"

namespace py = pybind11;
using namespace riskplan::planning;

namespace riskplan::bindings {

namespace {

/// Core shapes (Circle or ConvexPolygon objects) from a Python sequence; a TypeError names the first other one.
std::vector<riskplan::geometry::Shape> shapesOf(const py::sequence& items, const char* where) {
  std::vector<riskplan::geometry::Shape> out;
  for (std::size_t k = 0; k < items.size(); ++k) {
    py::handle h = items[k];
    if (py::isinstance<riskplan::geometry::Circle>(h))
      out.emplace_back(h.cast<riskplan::geometry::Circle>());
    else if (py::isinstance<riskplan::geometry::ConvexPolygon>(h))
      out.emplace_back(h.cast<riskplan::geometry::ConvexPolygon>());
    else
      throw py::type_error(std::string(where) + "[" + std::to_string(k) + "]: expected a Circle or ConvexPolygon, got " +
                           std::string(py::str(py::type::handle_of(h).attr("__name__"))));
  }
  return out;
}

/// Run plan()/grow() with the GIL released, polling for Ctrl-C.
template <class Method>
AoRrtResult runInterruptibly(AoRrtPlanner& planner, Method method) {
  bool interrupted = false;
  AoRrtResult result;
  {
    py::gil_scoped_release release;
    result = (planner.*method)([&interrupted] {
      py::gil_scoped_acquire acquire;
      if (PyErr_CheckSignals() != 0) {
        interrupted = true;
        return true;
      }
      return false;
    });
  }
  if (interrupted) throw py::error_already_set();
  return result;
}

void bindOptions(py::module_& m) {
  py::class_<AoRrtOptions> opts(m, "AoRrtOptions",
                                "Options of risk-aware AO-RRT (keyword constructor; AoRrtOptions.fields() lists "
                                "defaults, units and meaning).");
  RISKPLAN_BIND_OPTIONS(opts, AoRrtOptions, RISKPLAN_AORRT_OPTIONS_FIELDS, aorrtOptionsFromJson);
}

void bindProblem(py::module_& m) {
  m.def(
      "empirical_cvar", [](Eigen::VectorXd v, double alpha) { return risk::empiricalCvar(v, alpha); },
      py::arg("values"), py::arg("alpha"), "Mean of the worst alpha-fraction of values (fractional atom allowed).");

  py::class_<PlanningProblem>(m, "PlanningProblem",
                              "Model, obstacles, start, goal region and the set M; `unknown`: unseen space AO-RRT "
                              "prices per metre (AoRrtOptions.unknown_cost_per_m), not an obstacle.")
      .def(py::init([](dynamics::RoverModel model, risk::ObstacleField field, const Eigen::Vector2d& workspace,
                       const State& start, const State& goal, double tol_pos, double tol_heading,
                       const Disturbances& disturbances, const py::sequence& unknown) {
             const double r = field.robotRadius();
             PlanningProblem p(std::move(model), std::move(field), workspace, start, goal, tol_pos, tol_heading,
                               disturbances);
             auto shapes = shapesOf(unknown, "unknown");
             if (!shapes.empty()) p.unknown = std::make_shared<const UnknownSpace>(std::move(shapes), r);
             return p;
           }),
           py::arg("model"), py::arg("field"), py::arg("workspace"), py::arg("start"), py::arg("goal"),
           py::arg("goal_tolerance_position"), py::arg("goal_tolerance_heading"), py::arg("disturbances"),
           py::arg("unknown") = py::tuple())
      .def_property_readonly("unknown_regions", [](const PlanningProblem& p) { return p.unknown->regions().size(); },
                             "how many unknown regions the problem prices")
      .def(
          "unknown_length",
          [](const PlanningProblem& p, const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2,
                                                                                Eigen::RowMajor>>& xy) {
            return p.unknown->lengthInside(xy);
          },
          py::arg("xy"), "metres of the polyline (n, 2) along which the rover disc overlaps the unknown space")
      .def_readonly("start", &PlanningProblem::start)
      .def_readonly("goal", &PlanningProblem::goal)
      .def_readonly("disturbances", &PlanningProblem::disturbances)
      .def("in_goal", &PlanningProblem::inGoal, py::arg("x"));
}

void bindEdgeEvaluator(py::module_& m) {
  py::class_<EnsembleResult>(m, "EnsembleResult")
      .def_readonly("violation", &EnsembleResult::violation)
      .def_readonly("cvar", &EnsembleResult::cvar)
      .def_readonly("tracked", &EnsembleResult::tracked);

  py::class_<EdgeEvaluator>(m, "EdgeEvaluator", "One edge: nominal reference and closed-loop tracking under M.")
      .def(py::init<const PlanningProblem&, const ControlOptions&, double, double>(), py::arg("problem"),
           py::arg("control") = ControlOptions{}, py::arg("alpha") = 0.1, py::arg("clearance_margin") = 0.0,
           py::keep_alive<1, 2>())
      .def(
          "reference",
          [](const EdgeEvaluator& e, const State& x0, const Control& u, int n) {
            Trajectory out;
            const bool ok = e.reference(x0, u, n, out);
            return py::make_tuple(ok, out);
          },
          py::arg("x0"), py::arg("u"), py::arg("n"), "(valid, (n + 1, 5) reference substeps)")
      .def(
          "track",
          [](EdgeEvaluator& e, const Trajectory& ref, const Control& u, bool keep) {
            EnsembleResult out;
            e.track(ref, u, out, keep);
            return out;
          },
          py::arg("reference"), py::arg("u"), py::arg("keep_states") = false);
}

#define RISKPLAN_RECORD_TO_DICT_(type, name, value, doc) d[#name] = r.name;

/// A TreeStats as a dict, from its one field list (tree_records.hpp).
py::dict statsDict(const TreeStats& r) {
  py::dict d;
  RISKPLAN_TREE_STATS_FIELDS(RISKPLAN_RECORD_TO_DICT_)
  return d;
}

/// A ReplanReport as a dict, likewise.
py::dict reportDict(const ReplanReport& r) {
  py::dict d;
  RISKPLAN_REPLAN_REPORT_FIELDS(RISKPLAN_RECORD_TO_DICT_)
  return d;
}

#undef RISKPLAN_RECORD_TO_DICT_

py::dict timingsDict(const Timings& t) {
  py::dict d;
  d["total_s"] = t.total_s;
  d["ensemble_s"] = t.ensemble_s;
  d["reference_s"] = t.reference_s;
  d["nearest_s"] = t.nearest_s;
  d["first_solution_s"] = t.first_solution_s < 0 ? py::object(py::none()) : py::object(py::float_(t.first_solution_s));
  return d;
}

void bindPlanResult(py::module_& m) {
  py::class_<AoRrtResult>(m, "AoRrtResult")
      .def_property_readonly("status", [](const AoRrtResult& r) { return toString(r.status); })
      .def_readonly("has_solution", &AoRrtResult::has_solution)
      .def_readonly("cost", &AoRrtResult::cost)
      .def_readonly("states", &AoRrtResult::states)
      .def_readonly("controls", &AoRrtResult::controls)
      .def_readonly("substeps", &AoRrtResult::substeps)
      .def_readonly("durations", &AoRrtResult::durations)
      .def_readonly("edge_cvar", &AoRrtResult::edge_cvar)
      .def_readonly("edge_cost", &AoRrtResult::edge_cost)
      .def_readonly("nominal_risk", &AoRrtResult::nominal_risk,
                    "P_nom of the path: its nominal boundary risk, AO-RRT's chance constraint (chance.hpp)")
      .def_readonly("dense", &AoRrtResult::dense)
      .def_property_readonly("trace",
                             [](const AoRrtResult& r) {
                               Eigen::MatrixXd t(r.trace.size(), 3);
                               for (std::size_t i = 0; i < r.trace.size(); ++i)
                                 t.row(i) << r.trace[i].time_s, double(r.trace[i].iteration), r.trace[i].cost;
                               return t;
                             })
      .def_property_readonly("stats", [](const AoRrtResult& r) { return statsDict(r.stats); })
      .def_property_readonly("growth",
                             [](const AoRrtResult& r) {
                               Eigen::MatrixXd g(r.growth.size(), 3);
                               for (std::size_t i = 0; i < r.growth.size(); ++i)
                                 g.row(i) << double(r.growth[i].nodes), double(r.growth[i].iterations),
                                     r.growth[i].time_s;
                               return g;
                             },
                             "(G, 3): nodes, iterations, search time (s), each time the tree reaches a multiple of "
                             "1000 nodes")
      .def_property_readonly("timings", [](const AoRrtResult& r) { return timingsDict(r.timings); })
      .def_readonly("threads", &AoRrtResult::threads);
}

void bindPlanner(py::module_& m) {
  using Controls = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
  py::class_<AoRrtPlanner>(m, "AoRrtPlanner",
                           "Risk-aware AO-RRT that keeps its tree across replans (a copy of the problem is its own). "
                           "plan() and grow() release the GIL and honour Ctrl-C.")
      .def(py::init<const PlanningProblem&, AoRrtOptions>(), py::arg("problem"), py::arg("options"))
      .def(
          "plan", [](AoRrtPlanner& planner) { return runInterruptibly(planner, &AoRrtPlanner::plan); },
          "Plan from scratch until the time or iteration budget is spent (KeyboardInterrupt on Ctrl-C).")
      .def(
          "grow", [](AoRrtPlanner& planner) { return runInterruptibly(planner, &AoRrtPlanner::grow); },
          "Go on from the current tree with a fresh budget (the anytime search resumed).")
      .def("result", &AoRrtPlanner::result, "The tree's current best plan, without searching.")
      .def("clear", &AoRrtPlanner::clear, "Forget the tree; the next grow() starts from the seed.")
      .def(
          "advance",
          [](AoRrtPlanner& p, const State& x, double time_s) {
            ReplanReport r;
            {
              py::gil_scoped_release release;
              r = p.advance(x, time_s);
            }
            return reportDict(r);
          },
          py::arg("state"), py::arg("time_s"),
          "The committed prefix ends time_s (s) along the best path at `state`: re-root there and keep the subtree, "
          "or start from `state` and replay the rest of the path. A report dict (kept, dropped, seeded, ...).")
      .def(
          "update_obstacles",
          [](AoRrtPlanner& p, const risk::ObstacleField& field, std::optional<py::sequence> unknown) {
            auto space = p.problem().unknown;
            if (unknown) space = std::make_shared<const UnknownSpace>(shapesOf(*unknown, "unknown"), field.robotRadius());
            ReplanReport r;
            {
              py::gil_scoped_release release;
              r = p.updateMap(field, space);
            }
            return reportDict(r);
          },
          py::arg("field"), py::arg("unknown") = py::none(),
          "New obstacles for the kept tree: colliding edges go with their subtrees, CVaRs that may have changed are "
          "recomputed; `unknown` (shapes; None: unchanged) the new priced unknown space, each edge it may reach "
          "repriced. A report dict (kept, dropped, rechecked, recosted, repriced, ...).")
      .def(
          "seed",
          [](AoRrtPlanner& p, const Controls& controls, const Eigen::VectorXi& substeps) {
            return reportDict(p.seed(controls, substeps));
          },
          py::arg("controls"), py::arg("substeps"),
          "Replay a control path (K, 2) x (K,) substeps from the root as new nodes, up to the first invalid edge.")
      .def_property_readonly("problem", &AoRrtPlanner::problem, py::return_value_policy::reference_internal,
                             "The planner's own problem: its current start (root) and obstacles.")
      .def_property_readonly("threads", &AoRrtPlanner::threads)
      .def_property_readonly("options", &AoRrtPlanner::options)
      .def("set_options", &AoRrtPlanner::setOptions, py::arg("options"),
           "New options between calls (validated); the tree is kept unless the distance weights change.")
      .def("set_guide", &AoRrtPlanner::setGuide, py::arg("xy"),
           "A guiding route of positions (P, 2) m, drawn with the waypoint cache (aorrt.hpp); empty removes it.")
      .def_property_readonly("guide_size", &AoRrtPlanner::guideSize)
      .def("tree_nodes", &AoRrtPlanner::treeNodes, "(nodes, 6): x, y, theta, v_x, omega, cost")
      .def("tree_parents", &AoRrtPlanner::treeParents)
      .def("tree_controls", &AoRrtPlanner::treeControls, "(nodes, 2): each node's edge control (the root's 0)")
      .def("tree_substeps", &AoRrtPlanner::treeSubsteps, "(nodes,): each node's edge substeps (the root's 0)")
      .def("tree_edge_costs", &AoRrtPlanner::treeEdgeCosts, "(nodes,): each node's edge cost (the root's 0)");
}

void bindPathScore(py::module_& m) {
  py::class_<PathScore>(m, "PathScore")
      .def_readonly("valid", &PathScore::valid)
      .def_readonly("reaches_goal", &PathScore::reaches_goal)
      .def_readonly("cost", &PathScore::cost)
      .def_readonly("cvar_sum", &PathScore::cvar_sum)
      .def_readonly("effort", &PathScore::effort)
      .def_readonly("states", &PathScore::states);
  m.def("score_path", &scorePath, py::arg("problem"), py::arg("options"), py::arg("controls"), py::arg("substeps"),
        "Re-simulate and cost a control path with AO-RRT's edge cost (the one score for every planner).");
}

void bindStageMetrics(py::module_& m) {
  m.def(
      "stage_metrics",
      [](const PlanningProblem& problem, const Eigen::MatrixXd& states, const Eigen::MatrixXd& controls,
         const Eigen::VectorXi& substeps, const Eigen::VectorXd& durations, const DenseTrajectory& dense,
         const AoRrtOptions& scoring, std::optional<Eigen::VectorXd> edge_cvar,
         std::optional<TrackingSpread> spread) {
        StageMetrics s;
        {
          py::gil_scoped_release release;
          s = stageMetrics(problem, states, controls, substeps, durations, dense, scoring,
                           edge_cvar ? &*edge_cvar : nullptr, spread ? &*spread : nullptr);
        }
        py::dict d;
        d["joint_collision_risk"] = s.trajectory.joint_collision_risk;
        d["control_cost"] = s.trajectory.control_cost;
        d["min_clearance"] = s.trajectory.min_clearance;
        d["duration_s"] = s.trajectory.duration_s;
        d["knots"] = s.trajectory.knots;
        d["cvar_sum"] = s.cvar_sum;
        d["cvar_alpha"] = s.cvar_alpha;
        if (s.has_collision_probability) {
          d["collision_probability"] = s.collision_probability;
          d["collision_probability_worst"] = s.collision_probability_worst;
        }
        return d;
      },
      py::arg("problem"), py::arg("states"), py::arg("controls"), py::arg("substeps"), py::arg("durations"),
      py::arg("dense"), py::arg("scoring"), py::arg("edge_cvar") = py::none(), py::arg("spread") = py::none(),
      "The metrics of one stage on the scale of `scoring` (planning/stage_metrics.hpp), as a dict.");
}

}  // namespace

void bind_planning(py::module_& m) {
  m.attr("DEFAULT_CLEARANCE_MARGIN") = kDefaultClearanceMargin;
  m.attr("DEFAULT_RISK_BUDGET") = kDefaultRiskBudget;
  m.attr("ITERATION_BUDGET_TIME_LIMIT") = kIterationBudgetTimeLimit;
  m.def("checked_risk_budget", &checkedRiskBudget, py::arg("budget"), py::arg("where") = "risk_budget",
        "The budget when it is a probability in (0, 1]; else ValueError naming `where` (planning/risk_budget.hpp).");
  m.def(
      "budget_verdict",
      [](const std::string& status, bool has_solution, double p, double budget, bool timed_out) {
        const BudgetVerdict v = budgetVerdict(status, has_solution, p, budget, timed_out);
        py::dict d;
        d["within"] = v.within;
        d["over"] = v.over;
        d["status"] = v.status;
        d["nav2_error_code"] = static_cast<int>(v.nav2);
        d["nav2_error"] = toString(v.nav2);
        return d;
      },
      py::arg("status"), py::arg("has_solution"), py::arg("collision_probability"), py::arg("budget"),
      py::arg("timed_out") = false,
      "The risk budget's verdict on a plan (planning/risk_budget.hpp): a dict of within, over, status "
      "(over_risk_budget when over), nav2_error_code and nav2_error.");
  bindOptions(m);
  bindProblem(m);
  bindEdgeEvaluator(m);
  bindPlanResult(m);
  bindPlanner(m);
  bindPathScore(m);
  bindStageMetrics(m);
}

}  // namespace riskplan::bindings
