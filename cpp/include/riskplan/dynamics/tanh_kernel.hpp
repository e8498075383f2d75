// A branch-free, portable double-precision tanh for the residual network's
// hidden layers, written so the compiler can vectorise it (plain C++17, no
// intrinsics; builds the same on x86 and ARM).
//
// glibc's std::tanh costs ~23 ns per call and is not vectorised. This kernel:
//   y = 2|x| clamped to 40 (tanh(20) rounds to 1), the sign restored at the end;
//   e^y = 2^n e^r with y = n ln2 + r, |r| <= ln2 / 2 (Cody-Waite reduction),
//   e^r ~ P(r) / Q(r), the (5, 5) Pade approximant, Q(r) = P(-r), written as
//   P = E(r^2) + O(r), Q = E - O with E even and O odd (error < 1e-15 on |r|);
//   tanh x = (e^y - 1) / (e^y + 1) = ((s - 1) P + 2 O) / (s P + Q), s = 2^n,
//   which keeps full relative accuracy near 0 (the numerator is 2 O when n = 0).
// One division and ~30 other operations, no table, no branch. 2^n is built
// from the bits of the rounding shift, in 64-bit integer lanes only.
// tests/cpp/test_tanh_kernel holds it to 1e-15 (absolute) of std::tanh over
// [-30, 30] and to 4e-15 relative on magnitudes 1e-300 .. 1e3.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

// Kernels are forced inline so that a caller compiled for another target
// (the x86-64-v3 clone of the network kernel) compiles them for that target.
#if defined(__GNUC__)
#define RISKPLAN_KERNEL_INLINE inline __attribute__((always_inline))
#else
#define RISKPLAN_KERNEL_INLINE inline
#endif

namespace riskplan::dynamics {

RISKPLAN_KERNEL_INLINE double tanhKernel(double x) {
  constexpr double kInvLn2 = 1.44269504088896338700e+00;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kShift = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to the nearest integer
  const double ax = std::fabs(x);
  const double y = ax < 20.0 ? 2.0 * ax : 40.0;
  const double t = y * kInvLn2 + kShift;
  const double n = t - kShift;
  const double r = (y - n * kLn2Hi) - n * kLn2Lo;
  const double r2 = r * r;
  const double E = 1.0 + r2 * (1.0 / 9.0 + r2 * (1.0 / 1008.0));
  const double O = r * (0.5 + r2 * (1.0 / 72.0 + r2 * (1.0 / 30240.0)));
  // t = 1.5 * 2^52 + n exactly, so its bit pattern minus that of 1.5 * 2^52 is n.
  std::uint64_t t_bits, shift_bits;
  std::memcpy(&t_bits, &t, sizeof t_bits);
  std::memcpy(&shift_bits, &kShift, sizeof shift_bits);
  const std::uint64_t scale_bits = (t_bits - shift_bits + 1023u) << 52;
  double s;
  std::memcpy(&s, &scale_bits, sizeof s);
  const double P = E + O, Q = E - O;
  return std::copysign(((s - 1.0) * P + 2.0 * O) / (s * P + Q), x);  // odd by construction
}

/// In place over n contiguous values (a straight-line loop the compiler
/// vectorises; -fno-trapping-math is set on riskplan_core).
RISKPLAN_KERNEL_INLINE void tanhInPlace(double* v, long n) {
  for (long i = 0; i < n; ++i) v[i] = tanhKernel(v[i]);
}

}  // namespace riskplan::dynamics
