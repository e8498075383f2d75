#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "riskplan/dynamics/rover_model.hpp"

using namespace riskplan::dynamics;

namespace {
const std::string kModelPath = std::string(RISKPLAN_SOURCE_DIR) + "/python/riskplan/models/default_model.json";

nlohmann::json modelDoc() {
  std::ifstream in(kModelPath);
  return nlohmann::json::parse(in);
}
}  // namespace

TEST(RoverModel, NominalStraightLineMatchesClosedForm) {
  RoverParams p;
  RoverModel model(p, ResidualNetwork::zero());
  const State x0 = State::Zero();
  const int n = 40;
  const auto traj = model.rollout(x0, Control(0.4, 0.0), n, Disturbance::Zero());
  const double t = n * p.dt;
  const double v = 0.4 * (1.0 - std::exp(-t / p.tau_v));
  const double x = 0.4 * (t - p.tau_v * (1.0 - std::exp(-t / p.tau_v)));
  EXPECT_NEAR(traj(n, 3), v, 1e-7);
  EXPECT_NEAR(traj(n, 0), x, 1e-7);
  EXPECT_NEAR(traj(n, 1), 0.0, 1e-15);
}

TEST(RoverModel, DisturbanceActsAsConstantAcceleration) {
  RoverParams p;
  RoverModel model(p, ResidualNetwork::zero());
  const auto traj = model.rollout(State::Zero(), Control::Zero(), 30, Disturbance(0.1, -0.3));
  const double t = 30 * p.dt;
  EXPECT_NEAR(traj(30, 3), 0.1 * p.tau_v * (1.0 - std::exp(-t / p.tau_v)), 1e-7);
  EXPECT_NEAR(traj(30, 4), -0.3 * p.tau_omega * (1.0 - std::exp(-t / p.tau_omega)), 1e-7);
}

TEST(RoverModel, ClipsToCommandBounds) {
  RoverParams p;
  RoverModel model(p, ResidualNetwork::zero());
  const Control c = model.clip(Control(5.0, -5.0));
  EXPECT_EQ(c[0], p.v_cmd_max);
  EXPECT_EQ(c[1], p.omega_cmd_min);
  EXPECT_THROW(model.rollout(State::Zero(), c, -1, Disturbance::Zero()), std::invalid_argument);
}

TEST(ModelFile, BundledModelLoadsAndRespectsItsLipschitzBound) {
  const ModelFile file = loadModelFile(kModelPath);
  EXPECT_FALSE(file.residual.isZero());
  const double L = file.residual.lipschitzBound();
  EXPECT_LE(L, file.stored_lipschitz_bound * (1 + 1e-9));
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uv(-0.6, 0.6), uw(-1.2, 1.2);
  double worst = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector2d a(uv(rng), uw(rng)), b(uv(rng), uw(rng));
    const Eigen::Matrix2d d = file.residual.phi(a) - file.residual.phi(b);
    worst = std::max(worst, d.norm() / (a - b).norm());  // Frobenius = ||vec||_2
  }
  EXPECT_GT(worst, 0.0);
  EXPECT_LE(worst, L);
}

TEST(ModelFile, RefusesWrongVersionAndShapes) {
  auto doc = modelDoc();
  EXPECT_NO_THROW(parseModelDocument(doc));
  auto bad = doc;
  bad["format"] = "riskplan.residual/0";
  try {
    parseModelDocument(bad);
    FAIL() << "accepted a wrong format";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unsupported format"), std::string::npos);
  }
  bad = doc;
  bad["layers"][1]["W"][0].push_back(0.5);  // wrong width of one row
  EXPECT_THROW(parseModelDocument(bad), std::invalid_argument);
  bad = doc;
  bad["layers"][0]["b"].erase(0);
  EXPECT_THROW(parseModelDocument(bad), std::invalid_argument);
  bad = doc;
  bad["input_normalization"]["std"][0] = -1.0;
  EXPECT_THROW(parseModelDocument(bad), std::invalid_argument);
  bad = doc;
  bad["lipschitz_bound"] = 1e-3;  // a bound the weights do not satisfy
  EXPECT_THROW(parseModelDocument(bad), std::invalid_argument);
  bad = doc;
  bad.erase("rover");
  EXPECT_THROW(parseModelDocument(bad), std::invalid_argument);
  EXPECT_THROW(loadModelFile("/nonexistent/model.json"), std::invalid_argument);
}

TEST(RoverParams, JsonRoundTripAndChecks) {
  RoverParams p;
  p.tau_v = 0.42;
  const RoverParams q = roverParamsFromJson(toJson(p));
  EXPECT_EQ(q.tau_v, 0.42);
  auto j = toJson(p);
  j["wheel_base"] = 0.3;
  EXPECT_THROW(roverParamsFromJson(j), std::invalid_argument);
  j = toJson(p);
  j.erase("dt");
  EXPECT_THROW(roverParamsFromJson(j), std::invalid_argument);
  p.tau_omega = -1.0;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = RoverParams();
  p.v_cmd_min = 1.0;
  EXPECT_THROW(p.validate(), std::invalid_argument);
}

TEST(ModelFile, FixedKernelEqualsTheDynamicPass) {
  // the bundled 2-16-16-4 model runs on the fixed-size kernel; it must compute what the generic Eigen pass does
  const ModelFile file = loadModelFile(kModelPath);
  ASSERT_EQ(file.residual.kernelName(), "fixed 16x16");
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> v(-0.5, 0.8), w(-1.5, 1.5);
  double worst = 0.0;
  double lanes_in[2 * 9], lanes_out[4 * 9];
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector2d x(v(rng), w(rng));
    worst = std::max(worst, (file.residual.phi(x) - file.residual.phiDynamic(x)).cwiseAbs().maxCoeff());
    lanes_in[2 * (i % 9)] = x[0];
    lanes_in[2 * (i % 9) + 1] = x[1];
    if (i % 9 == 8) {
      file.residual.phiLanes(lanes_in, 2, 9, lanes_out);
      for (int m = 0; m < 9; ++m) {  // vec(Phi) row by row: Phi00, Phi01, Phi10, Phi11
        const Eigen::Matrix2d ref = file.residual.phiDynamic({lanes_in[2 * m], lanes_in[2 * m + 1]});
        for (int e = 0; e < 4; ++e) EXPECT_NEAR(lanes_out[4 * m + e], ref(e / 2, e % 2), 1e-13) << "entry " << e;
      }
      // the ensemble's own layout: lanes of a 5 x M state block, v_x and omega at rows 3 and 4
      double states[5 * 9], from_states[4 * 9];
      for (int m = 0; m < 9; ++m) {
        for (int r = 0; r < 5; ++r) states[5 * m + r] = 100.0 + r;  // rows the kernel must not read
        states[5 * m + 3] = lanes_in[2 * m];
        states[5 * m + 4] = lanes_in[2 * m + 1];
      }
      file.residual.phiLanes(states + 3, 5, 9, from_states);
      for (int k = 0; k < 4 * 9; ++k) EXPECT_EQ(from_states[k], lanes_out[k]);
    }
  }
  EXPECT_LE(worst, 1e-13);
  // an architecture without a fixed kernel takes the dynamic pass
  nlohmann::json doc = modelDoc();
  doc["architecture"]["hidden"] = {16};
  doc["layers"] = {doc["layers"][0], doc["layers"][2]};
  doc["layers"][1]["W"] = std::vector<std::vector<double>>(4, std::vector<double>(16, 0.01));
  doc["lipschitz_bound"] = 1e6;
  const ModelFile small = parseModelDocument(doc);
  EXPECT_EQ(small.residual.kernelName(), "dynamic");
}
