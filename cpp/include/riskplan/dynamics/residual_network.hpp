// The learned residual d(v, u) ~ Phi(v) u of the paper's "Dynamics" section:
// an MLP Phi: R^2 -> R^{2x2} on the velocity state v = [v_x, omega], with
// tanh hidden layers whose weights are spectrally normalised in training, so
// that its Lipschitz constant is bounded by construction. The forward pass is
// plain Eigen; weights come from the model file written by Python.
//
// Model file (JSON, format "riskplan.residual/1"):
//   {"format": "riskplan.residual/1",
//    "architecture": {"input": 2, "hidden": [h1, ...], "output": 4, "activation": "tanh"},
//    "input_normalization": {"mean": [2], "std": [2]},      // z = (v - mean) / std
//    "layers": [{"W": [[out x in]], "b": [out]}, ...],     // last layer linear
//    "output_scale": s,                                     // vec(Phi) = s * MLP(z), row-major 2x2
//    "lipschitz_bound": L,   // ||vec Phi(v1) - vec Phi(v2)||_2 <= L ||v1 - v2||_2
//    "rover": {RoverParams},  ...}
#pragma once

#include <Eigen/Core>
#include <memory>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "riskplan/dynamics/mlp_kernel.hpp"
#include "riskplan/dynamics/rover_params.hpp"

namespace riskplan::dynamics {

inline constexpr const char* kResidualFormat = "riskplan.residual/1";

class ResidualNetwork {
 public:
  static constexpr int kMaxWidth = 128;  ///< widest layer the reader accepts
  /// A network whose output is identically zero (the nominal model).
  static ResidualNetwork zero();
  /// Parse and validate a model document; throws std::invalid_argument with the reason.
  static ResidualNetwork fromJson(const nlohmann::json& doc);

  /// Phi(v) for the velocity state v = [v_x (m/s), omega (rad/s)]; 2x2, maps u to (m/s^2, rad/s^2).
  Eigen::Matrix2d phi(const Eigen::Vector2d& v) const;
  /// vec(Phi(v)) row-major into out[4]: the hot-path form (the fixed-size
  /// kernel when the architecture has one, else the dynamic pass).
  void phiInto(double v_x, double omega, double* out) const;
  /// Phi for M lanes: lane m reads v_x = v[m * stride], omega = v[m * stride + 1]
  /// and writes vec(Phi) to out[4 m .. 4 m + 3]. The ensemble rollouts' form.
  void phiLanes(const double* v, long stride, long M, double* out) const;
  /// The dynamic-size pass for any architecture: the reference the fixed
  /// kernel is tested against.
  Eigen::Matrix2d phiDynamic(const Eigen::Vector2d& v) const;
  /// "fixed 16x16" where a fixed-size kernel serves this architecture, else "dynamic".
  std::string kernelName() const;
  /// d(v, u) = Phi(v) u.
  Eigen::Vector2d residual(const Eigen::Vector2d& v, const Eigen::Vector2d& u) const { return phi(v) * u; }

  /// The Lipschitz bound recomputed from the stored weights (product of exact
  /// spectral norms, times the input-normalisation gain and output scale).
  double lipschitzBound() const;
  bool isZero() const { return layers_.empty(); }

 private:
  struct Layer {
    Eigen::MatrixXd W;
    Eigen::VectorXd b;
  };
  /// Architectures with a compile-time kernel (the bundled model's); others use the dynamic pass.
  using Fixed16x16 = FixedTanhMlp<16, 16>;
  std::shared_ptr<const Fixed16x16> fixed_;  // set when the architecture is 2-16-16-4
  std::vector<Layer> layers_;
  Eigen::Vector2d mean_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d inv_std_ = Eigen::Vector2d::Ones();
  double output_scale_ = 1.0;
};

/// A model file: the residual network and the rover parameters it was trained with.
struct ModelFile {
  RoverParams rover;
  ResidualNetwork residual = ResidualNetwork::zero();
  double stored_lipschitz_bound = 0.0;
};

/// Read a model file; throws std::invalid_argument naming the file and the reason.
ModelFile loadModelFile(const std::string& path);
ModelFile parseModelDocument(const nlohmann::json& doc);

}  // namespace riskplan::dynamics
