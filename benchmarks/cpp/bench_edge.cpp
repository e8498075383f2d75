// Micro-benchmark of the hot paths of one AO-RRT edge, in C++ alone:
// residual forward pass (single and over the M lanes), one RK4 step, the
// nominal reference and the closed-loop ensemble tracking. Medians of 7.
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
  std::printf("network kernel: %s\n", file.residual.kernelName().c_str());
  return 0;
}
