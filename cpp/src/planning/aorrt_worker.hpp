// The internals AO-RRT's three sources share (aorrt.cpp: the search; aorrt_replan.cpp: advance, updateObstacles,
// seed and compact; aorrt_views.cpp: results and the tree's arrays): a thread's workspace and the clock.
#pragma once

#include <chrono>
#include <limits>

#include "riskplan/planning/aorrt.hpp"

namespace riskplan::planning::aorrt_detail {

using Clock = std::chrono::steady_clock;

inline double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

inline constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace riskplan::planning::aorrt_detail

namespace riskplan::planning {

/// A thread's own workspace: its edge evaluator and trajectory buffers, and the time its work took.
struct AoRrtPlanner::Worker {
  Worker(const PlanningProblem& problem, const AoRrtOptions& o, double margin)
      : evaluator(problem, o.control, o.alpha, margin) {}
  EdgeEvaluator evaluator;
  Trajectory candidate, best;
  EnsembleResult ensemble;
  double ensemble_s = 0.0, reference_s = 0.0, nearest_s = 0.0;
};

}  // namespace riskplan::planning
