// The residual network's forward pass at a fixed architecture: 2 inputs,
// tanh hidden layers of H1 and H2 units (multiples of 4), 4 linear outputs.
// Compile-time sizes keep every layer in registers and aligned stack arrays,
// with no allocation and no size checks in the loop.
//
// Same arithmetic as ResidualNetwork's dynamic path: z = (v - mean) * inv_std;
// h1 = tanh(W1 z + b1); h2 = tanh(W2 h1 + b2); vec(Phi) = scale * (W3 h2 + b3).
// The products are written over GCC/Clang generic 4-double vectors, one per
// group of 4 output units, with the columns of W stored as such vectors:
// "h_out += W[:, j] * h_in[j]" is then one vector multiply-add per group,
// which the compiler lowers to whatever the target has (two SSE2 or NEON
// registers, or one AVX register) without intrinsics.
// The tanh layers run tanh_kernel.hpp's loop over the layer's values, which
// the compiler auto-vectorises for the target (SSE2, AVX2 or NEON).
#pragma once

#include <Eigen/Core>

#include "riskplan/dynamics/tanh_kernel.hpp"

#if !defined(__GNUC__)
#error "riskplan's network kernel uses GCC/Clang generic vectors (any target GCC or Clang supports)"
#endif
// The kernels are always inlined, so no 4-double vector crosses a call
// boundary: GCC's note that their ABI differs with AVX does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace riskplan::dynamics {

typedef double Vec4 __attribute__((vector_size(32)));

template <int H1, int H2>
class FixedTanhMlp {
  static_assert(H1 % 4 == 0 && H2 % 4 == 0, "hidden widths must be multiples of 4 (and even, for kSplit)");
  static constexpr int kG1 = H1 / 4, kG2 = H2 / 4;

 public:
  static constexpr int kHidden1 = H1;
  static constexpr int kHidden2 = H2;

  /// From the dynamic layers (W: out x in); sizes are the caller's to check.
  FixedTanhMlp(const Eigen::MatrixXd& W1, const Eigen::VectorXd& b1, const Eigen::MatrixXd& W2,
               const Eigen::VectorXd& b2, const Eigen::MatrixXd& W3, const Eigen::VectorXd& b3,
               const Eigen::Vector2d& mean, const Eigen::Vector2d& inv_std, double output_scale)
      : mean0_(mean[0]), mean1_(mean[1]), inv_std0_(inv_std[0]), inv_std1_(inv_std[1]), scale_(output_scale) {
    for (int g = 0; g < kG1; ++g)
      for (int l = 0; l < 4; ++l) {
        w1_[0][g][l] = W1(4 * g + l, 0);
        w1_[1][g][l] = W1(4 * g + l, 1);
        b1_[g][l] = b1[4 * g + l];
      }
    for (int j = 0; j < H1; ++j)
      for (int g = 0; g < kG2; ++g)
        for (int l = 0; l < 4; ++l) w2_[j][g][l] = W2(4 * g + l, j);
    for (int g = 0; g < kG2; ++g)
      for (int l = 0; l < 4; ++l) b2_[g][l] = b2[4 * g + l];
    for (int j = 0; j < H2; ++j)
      for (int l = 0; l < 4; ++l) w3_[j][l] = W3(l, j);
    for (int l = 0; l < 4; ++l) b3_[l] = b3[l];
  }

  /// vec(Phi(v)) (row-major 2x2) into out[4], for v = (v_x m/s, omega rad/s).
  /// kSplit: two sets of accumulators (even and odd j), which halves each
  /// layer's dependency chain where the target has the registers for them
  /// (AVX: 16 ymm, NEON: 32 q); SSE2's 16 xmm registers hold one set only.
  template <bool kSplit>
  RISKPLAN_KERNEL_INLINE void phi(double v_x, double omega, double* out) const {
    const double z0 = (v_x - mean0_) * inv_std0_, z1 = (omega - mean1_) * inv_std1_;
    Vec4 h1[kG1];
    for (int g = 0; g < kG1; ++g) h1[g] = w1_[0][g] * z0 + w1_[1][g] * z1 + b1_[g];
    tanhInPlace(reinterpret_cast<double*>(h1), H1);
    const double* a = reinterpret_cast<const double*>(h1);
    Vec4 even[kG2], odd[kG2];
    for (int g = 0; g < kG2; ++g) even[g] = odd[g] = Vec4{0.0, 0.0, 0.0, 0.0};
    for (int j = 0; j < H1; j += 1 + kSplit)
      for (int g = 0; g < kG2; ++g) {
        even[g] += w2_[j][g] * a[j];
        if (kSplit) odd[g] += w2_[j + 1][g] * a[j + 1];
      }
    Vec4 h2[kG2];
    for (int g = 0; g < kG2; ++g) h2[g] = (kSplit ? even[g] + odd[g] : even[g]) + b2_[g];
    tanhInPlace(reinterpret_cast<double*>(h2), H2);
    const double* b = reinterpret_cast<const double*>(h2);
    Vec4 o_even = {0.0, 0.0, 0.0, 0.0}, o_odd = {0.0, 0.0, 0.0, 0.0};
    for (int j = 0; j < H2; j += 1 + kSplit) {
      o_even += w3_[j] * b[j];
      if (kSplit) o_odd += w3_[j + 1] * b[j + 1];
    }
    const Vec4 o = ((kSplit ? o_even + o_odd : o_even) + b3_) * scale_;
    for (int l = 0; l < 4; ++l) out[l] = o[l];
  }

 private:
  Vec4 w1_[2][kG1];
  Vec4 b1_[kG1];
  Vec4 w2_[H1][kG2];  // column j of W2, in groups of 4 rows
  Vec4 b2_[kG2];
  Vec4 w3_[H2];       // column j of W3
  Vec4 b3_;
  double mean0_, mean1_, inv_std0_, inv_std1_, scale_;
};

}  // namespace riskplan::dynamics
