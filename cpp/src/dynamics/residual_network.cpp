#include "riskplan/dynamics/residual_network.hpp"

#include "riskplan/base/json_file.hpp"

#include <Eigen/SVD>

#include "riskplan/dynamics/tanh_kernel.hpp"
#include <cmath>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace riskplan::dynamics {
namespace {

[[noreturn]] void fail(const std::string& what) { throw std::invalid_argument(what); }

// The fixed-size kernel is the hot path of every rollout. On x86-64 the
// portable baseline (SSE2, no FMA) runs it at about a fifth of the speed of
// the AVX2 + FMA code that every x86-64 CPU since 2013-2015 can run, so the
// default build compiles it twice and picks one at load time: the binary
// still runs on any x86-64 and uses AVX2 + FMA where the CPU has them. A
// host-tuned build (RISKPLAN_NATIVE) or one for aarch64 (NEON and FMA are
// baseline there) needs no dispatch; RISKPLAN_NO_DISPATCH turns it off.
// FMA rounds once where mul + add rounds twice, and the two paths sum in
// another order: the same build on CPUs with and without AVX2 agrees to
// ~1e-16 per operation, not bit for bit.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__AVX2__) && !defined(RISKPLAN_NO_DISPATCH)
#define RISKPLAN_X86_DISPATCH 1
#endif

using Fixed16x16 = FixedTanhMlp<16, 16>;

#if defined(__SSE2__) && !defined(__AVX__)
constexpr bool kSplitHere = false;  // 16 xmm registers: one set of accumulators
#else
constexpr bool kSplitHere = true;
#endif

void phiLanesHere(const Fixed16x16& net, const double* v, long stride, long M, double* out) {
  for (long m = 0; m < M; ++m) net.phi<kSplitHere>(v[m * stride], v[m * stride + 1], out + 4 * m);
}

#ifdef RISKPLAN_X86_DISPATCH
__attribute__((target("arch=x86-64-v3"))) void phiLanesAvx2(const Fixed16x16& net, const double* v, long stride,
                                                            long M, double* out) {
  for (long m = 0; m < M; ++m) net.phi<true>(v[m * stride], v[m * stride + 1], out + 4 * m);
}

using LanesFn = void (*)(const Fixed16x16&, const double*, long, long, double*);
LanesFn phiLanesForThisCpu() {  // chosen once, on first use (thread-safe, no static-initialisation order)
  static const LanesFn chosen = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? phiLanesAvx2 : phiLanesHere;
  }();
  return chosen;
}
#else
using LanesFn = void (*)(const Fixed16x16&, const double*, long, long, double*);
constexpr LanesFn phiLanesForThisCpu() { return phiLanesHere; }
#endif

void fixedPhiLanes(const Fixed16x16& net, const double* v, long stride, long M, double* out) {
  phiLanesForThisCpu()(net, v, stride, M, out);
}

void fixedPhi(const Fixed16x16& net, double v_x, double omega, double* out) {
  const double v[2] = {v_x, omega};
  phiLanesForThisCpu()(net, v, 2, 1, out);
}

Eigen::VectorXd vectorOf(const nlohmann::json& j, const std::string& what) {
  if (!j.is_array()) fail(what + ": expected an array");
  Eigen::VectorXd v(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number()) fail(what + ": element " + std::to_string(i) + " is not a number");
    v[i] = j[i].get<double>();
    if (!std::isfinite(v[i])) fail(what + ": element " + std::to_string(i) + " is not finite");
  }
  return v;
}

Eigen::MatrixXd matrixOf(const nlohmann::json& j, const std::string& what) {
  if (!j.is_array() || j.empty()) fail(what + ": expected a non-empty array of rows");
  const std::size_t cols = j[0].is_array() ? j[0].size() : 0;
  Eigen::MatrixXd m(j.size(), cols);
  for (std::size_t r = 0; r < j.size(); ++r) {
    const Eigen::VectorXd row = vectorOf(j[r], what + " row " + std::to_string(r));
    if (static_cast<std::size_t>(row.size()) != cols) fail(what + ": rows of unequal length");
    m.row(r) = row.transpose();
  }
  return m;
}

double spectralNorm(const Eigen::MatrixXd& W) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(W);
  return svd.singularValues().size() ? svd.singularValues()(0) : 0.0;
}

}  // namespace

ResidualNetwork ResidualNetwork::zero() { return ResidualNetwork(); }

ResidualNetwork ResidualNetwork::fromJson(const nlohmann::json& doc) {
  if (!doc.is_object()) fail("model: expected a JSON object");
  if (!doc.contains("format") || !doc["format"].is_string())
    fail("model: missing 'format' (expected \"" + std::string(kResidualFormat) + "\")");
  if (doc["format"].get<std::string>() != kResidualFormat)
    fail("model: unsupported format \"" + doc["format"].get<std::string>() + "\" (this build reads \"" +
         kResidualFormat + "\")");
  for (const char* key : {"architecture", "input_normalization", "layers", "output_scale"})
    if (!doc.contains(key)) fail(std::string("model: missing '") + key + "'");
  const auto& arch = doc["architecture"];
  if (!arch.is_object() || arch.value("input", -1) != 2 || arch.value("output", -1) != 4)
    fail("model: architecture must map input 2 (v_x, omega) to output 4 (Phi, 2x2)");
  if (arch.value("activation", std::string()) != "tanh") fail("model: activation must be \"tanh\"");

  ResidualNetwork net;
  const auto& norm = doc["input_normalization"];
  for (const char* key : {"mean", "std"})
    if (!norm.is_object() || !norm.contains(key)) fail(std::string("model: missing 'input_normalization.") + key + "'");
  const Eigen::VectorXd mean = vectorOf(norm["mean"], "model: input_normalization.mean");
  const Eigen::VectorXd std = vectorOf(norm["std"], "model: input_normalization.std");
  if (mean.size() != 2 || std.size() != 2)
    fail("model: input_normalization: expected 2 values, got " + std::to_string(mean.size()) + " and " +
         std::to_string(std.size()));
  if ((std.array() <= 0.0).any()) fail("model: input_normalization.std must be > 0");
  net.mean_ = mean;
  net.inv_std_ = std.cwiseInverse();
  if (!doc["output_scale"].is_number()) fail("model: output_scale must be a number");
  net.output_scale_ = doc["output_scale"].get<double>();
  if (!std::isfinite(net.output_scale_)) fail("model: output_scale must be finite");

  const auto& layers = doc["layers"];
  if (!layers.is_array() || layers.empty()) fail("model: 'layers' must be a non-empty array");
  Eigen::Index expected_in = 2;
  for (std::size_t i = 0; i < layers.size(); ++i) {
    const std::string what = "model: layers[" + std::to_string(i) + "]";
    for (const char* key : {"W", "b"})
      if (!layers[i].is_object() || !layers[i].contains(key)) fail(what + ": missing '" + key + "'");
    Layer layer{matrixOf(layers[i]["W"], what + ".W"), vectorOf(layers[i]["b"], what + ".b")};
    if (layer.W.cols() != expected_in)
      fail(what + ".W: expected " + std::to_string(expected_in) + " columns, got " + std::to_string(layer.W.cols()));
    if (layer.W.rows() > kMaxWidth)
      fail(what + ".W: " + std::to_string(layer.W.rows()) + " units; at most " + std::to_string(kMaxWidth) + " supported");
    if (layer.b.size() != layer.W.rows())
      fail(what + ".b: expected " + std::to_string(layer.W.rows()) + " values, got " + std::to_string(layer.b.size()));
    expected_in = layer.W.rows();
    net.layers_.push_back(std::move(layer));
  }
  if (expected_in != 4) fail("model: last layer must have 4 outputs, got " + std::to_string(expected_in));
  const auto hidden = arch.value("hidden", nlohmann::json::array());
  if (!hidden.is_array() || hidden.size() + 1 != layers.size())
    fail("model: architecture.hidden does not match the number of layers");
  for (std::size_t i = 0; i < hidden.size(); ++i)
    if (!hidden[i].is_number_integer() || hidden[i].get<Eigen::Index>() != net.layers_[i].W.rows())
      fail("model: architecture.hidden[" + std::to_string(i) + "] does not match layers[" + std::to_string(i) + "]");
  const auto& L = net.layers_;
  if (L.size() == 3 && L[0].W.rows() == Fixed16x16::kHidden1 && L[1].W.rows() == Fixed16x16::kHidden2)
    net.fixed_ = std::make_shared<const Fixed16x16>(L[0].W, L[0].b, L[1].W, L[1].b, L[2].W, L[2].b, net.mean_,
                                                    net.inv_std_, net.output_scale_);
  return net;
}

void ResidualNetwork::phiInto(double v_x, double omega, double* out) const {
  if (fixed_) {
    fixedPhi(*fixed_, v_x, omega, out);
    return;
  }
  const Eigen::Matrix2d p = phiDynamic(Eigen::Vector2d(v_x, omega));
  out[0] = p(0, 0), out[1] = p(0, 1), out[2] = p(1, 0), out[3] = p(1, 1);
}

void ResidualNetwork::phiLanes(const double* v, long stride, long M, double* out) const {
  if (fixed_) {
    fixedPhiLanes(*fixed_, v, stride, M, out);
    return;
  }
  for (long m = 0; m < M; ++m) phiInto(v[m * stride], v[m * stride + 1], out + 4 * m);
}

Eigen::Matrix2d ResidualNetwork::phi(const Eigen::Vector2d& v) const {
  if (!fixed_) return phiDynamic(v);
  double p[4];
  fixedPhi(*fixed_, v[0], v[1], p);
  Eigen::Matrix2d out;
  out << p[0], p[1], p[2], p[3];
  return out;
}

std::string ResidualNetwork::kernelName() const {
  if (fixed_) return "fixed " + std::to_string(Fixed16x16::kHidden1) + "x" + std::to_string(Fixed16x16::kHidden2);
  return layers_.empty() ? "zero" : "dynamic";
}

Eigen::Matrix2d ResidualNetwork::phiDynamic(const Eigen::Vector2d& v) const {
  if (layers_.empty()) return Eigen::Matrix2d::Zero();
  // Stack buffers (widths are checked <= kMaxWidth when the file is read): no heap traffic.
  using Buffer = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxWidth, 1>;
  Buffer h = (v - mean_).cwiseProduct(inv_std_), next;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    next.resize(layers_[i].W.rows());
    next.noalias() = layers_[i].W * h;
    next += layers_[i].b;
    if (i + 1 < layers_.size()) tanhInPlace(next.data(), next.size());
    h.swap(next);
  }
  Eigen::Matrix2d out;
  out << h[0], h[1], h[2], h[3];  // row-major
  return output_scale_ * out;
}

double ResidualNetwork::lipschitzBound() const {
  if (layers_.empty()) return 0.0;
  double L = std::abs(output_scale_) * inv_std_.maxCoeff();
  for (const auto& layer : layers_) L *= spectralNorm(layer.W);
  return L;
}

namespace {

ModelFile parseModelDocumentChecked(const nlohmann::json& doc) {
  ModelFile model;
  model.residual = ResidualNetwork::fromJson(doc);
  if (!doc.contains("rover")) fail("model: missing 'rover' (the rover parameters it was trained with)");
  model.rover = roverParamsFromJson(doc["rover"]);
  if (!doc.contains("lipschitz_bound") || !doc["lipschitz_bound"].is_number())
    fail("model: missing 'lipschitz_bound'");
  model.stored_lipschitz_bound = doc["lipschitz_bound"].get<double>();
  if (!std::isfinite(model.stored_lipschitz_bound)) fail("model: lipschitz_bound must be finite");
  const double recomputed = model.residual.lipschitzBound();
  if (recomputed > model.stored_lipschitz_bound * (1.0 + 1e-9) + 1e-12)
    fail("model: stored lipschitz_bound " + std::to_string(model.stored_lipschitz_bound) +
         " is below the bound of its weights, " + std::to_string(recomputed));
  return model;
}

}  // namespace

ModelFile parseModelDocument(const nlohmann::json& doc) {
  try {
    return parseModelDocumentChecked(doc);
  } catch (const nlohmann::json::exception& e) {  // a type the checks above did not foresee: still a file problem
    fail(std::string("model: malformed document: ") + e.what());
  }
}

ModelFile loadModelFile(const std::string& path) {
  const nlohmann::json doc = base::readJsonFile(path);
  try {
    return parseModelDocument(doc);
  } catch (const std::invalid_argument& e) {
    fail(path + ": " + e.what());
  } catch (const nlohmann::json::exception& e) {
    fail(path + ": malformed model: " + e.what());
  }
}

}  // namespace riskplan::dynamics
