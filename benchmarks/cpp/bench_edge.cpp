// Micro-benchmark of the hot paths of one AO-RRT edge, in C++ alone:
// residual forward pass (single and over the M lanes), one RK4 step, the
// nominal reference and the closed-loop ensemble tracking; and on a drive's
// map of 40 rocks, the RiskSDF query (beside the loop over every rock it
// replaces, in the same run) and the tracked edge. Medians of 7.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "riskplan/planning/edge_evaluator.hpp"

using namespace riskplan;
using Clock = std::chrono::steady_clock;

template <class F>
double medianNs(F&& f, int inner) {
  std::vector<double> t;
  for (int r = 0; r < 7; ++r) {
    const auto a = Clock::now();
    for (int i = 0; i < inner; ++i) f();
    t.push_back(std::chrono::duration<double, std::nano>(Clock::now() - a).count() / inner);
  }
  std::sort(t.begin(), t.end());
  return t[3];
}

int main(int argc, char** argv) {
  const std::string model_path = argc > 1 ? argv[1] : "python/riskplan/models/default_model.json";
  const auto file = dynamics::loadModelFile(model_path);
  dynamics::RoverModel model(file);
  risk::ObstacleField field({{geometry::Circle({4.0, 3.65}, 0.35), 0.3}, {geometry::Circle({4.0, 2.35}, 0.35), 0.3},
                             {geometry::ConvexPolygon({{2.3, 4.6}, {3.0, 4.6}, {3.0, 5.1}, {2.3, 5.1}}), 0.04}},
                            0.2);
  planning::Disturbances W(2, 9);
  for (int i = 0; i < 9; ++i) W.col(i) << -0.13 + 0.135 * (i / 3), -0.5 + 0.5 * (i % 3);
  planning::State start, goal;
  start << 1.0, 3.0, 0.0, 0.3, 0.0;
  goal << 7.0, 3.0, 0.0, 0.0, 0.0;
  planning::PlanningProblem problem(model, field, {8.0, 6.0}, start, goal, 0.25, 0.0, W);
  planning::EdgeEvaluator ev(problem, {}, 0.1);
  planning::Trajectory ref;
  const planning::Control u(0.4, 0.2);
  volatile double sink = 0;
  Eigen::Matrix<double, 4, Eigen::Dynamic> out(4, 9);
  Eigen::Matrix<double, 2, Eigen::Dynamic> V = Eigen::Matrix<double, 2, Eigen::Dynamic>::Random(2, 9);
  std::printf("phi (one v)            %8.0f ns\n", medianNs([&] { sink = sink + file.residual.phi(V.col(0))(0, 0); }, 20000));
  std::printf("phiLanes (M = 9)       %8.0f ns\n", medianNs([&] { file.residual.phiLanes(V.data(), 2, 9, out.data()); sink = sink + out(0, 0); }, 20000));
  std::printf("RK4 step               %8.0f ns\n", medianNs([&] { sink = sink + model.step(start, u, dynamics::Disturbance::Zero())[0]; }, 20000));
  std::printf("reference (12 steps)   %8.0f ns\n", medianNs([&] { ev.reference(start, u, 12, ref); }, 2000));
  planning::EnsembleResult res;
  std::printf("track (12 steps x 9)   %8.0f ns\n", medianNs([&] { ev.track(ref, u, res); }, 500));
  std::printf("riskSdf (one point)    %8.0f ns\n", medianNs([&] { sink = sink + field.riskSdfWithKappa({3.0, 2.0}, 1.7); }, 20000));
  std::printf("isValid (one point)    %8.0f ns\n", medianNs([&] { sink = sink + problem.checker->isValid({3.0, 2.0}); }, 20000));
  // a drive's perceived map: 40 rocks on a 10 x 6 m field (8 x 5 grid, circles and hexagons alternating), the
  // edge run past them; the minimum queries skip rocks by their bounding discs, against the loop over every rock
  std::vector<risk::Obstacle> rocks;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 5; ++j) {
      const geometry::Vec2 c(0.6 + 1.25 * i, 0.6 + 1.2 * j + 0.3 * (i % 2));
      if ((i + j) % 2 == 0) {
        rocks.push_back({geometry::Circle(c, 0.25), 0.05});
        continue;
      }
      std::vector<geometry::Vec2> hex;
      for (int k = 0; k < 6; ++k) hex.push_back(c + 0.25 * geometry::Vec2(std::cos(1.0472 * k), std::sin(1.0472 * k)));
      rocks.push_back({geometry::ConvexPolygon(hex), 0.05});
    }
  risk::ObstacleField many(rocks, 0.2);
  const geometry::Vec2 q(3.0, 2.0);
  const double kappa = risk::cvarKappa(0.01);
  const double pruned = medianNs([&] { sink = sink + many.riskSdfWithKappa(q, kappa); }, 20000);
  const double every = medianNs([&] {
    double best = 1e300;
    for (std::size_t i = 0; i < many.size(); ++i) best = std::min(best, many.clearance(i, q) - kappa * many.obstacles()[i].sigma);
    sink = sink + best;
  }, 20000);
  std::printf("riskSdf, 40 rocks      %8.0f ns\n", pruned);
  std::printf("  ... every rock         %8.0f ns\n", every);
  planning::State between, beyond;
  between << 1.25, 1.2, 0.3, 0.3, 0.0;   // between rocks, heading along a gap
  beyond << 7.5, 2.7, 0.0, 0.0, 0.0;
  planning::PlanningProblem field_problem(model, many, {10.0, 6.0}, between, beyond, 0.25, 0.0, W);
  planning::EdgeEvaluator ev40(field_problem, {}, 0.1);
  planning::Trajectory ref40;
  ev40.reference(between, u, 12, ref40);
  std::printf("track, 40 rocks        %8.0f ns\n", medianNs([&] { ev40.track(ref40, u, res); }, 500));
  std::printf("network kernel: %s\n", file.residual.kernelName().c_str());
  return 0;
}
