// A branch-free, portable double-precision tanh for the residual network's
// hidden layers, written so the compiler can vectorise it (plain C++17, no
// intrinsics; builds the same on x86 and ARM).
//
// glibc's std::tanh costs ~23 ns per call on the reference machine and was
// three quarters of an AO-RRT edge. This kernel:
//   |x| <= 0.625: tanh x = x + x z P(z) / Q(z), z = x^2 (the Cephes rational form);
//   |x| >  0.625: tanh x = sign(x) (1 - 2 / (exp(2|x|) + 1)), with exp by
//                 range reduction x = n ln2 + r and a degree-13 Taylor
//                 polynomial on |r| <= ln2 / 2, scaled by 2^n through its bits.
// Both branches are computed and one is selected. tests/cpp/test_tanh_kernel
// holds it to within 4e-16 (absolute) of std::tanh over [-30, 30].
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace riskplan::dynamics {

inline double expKernel(double x) {
  // caller keeps x in [-700, 700]
  constexpr double kInvLn2 = 1.44269504088896338700e+00;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  constexpr double kShift = 6755399441055744.0;  // 1.5 * 2^52: rounds to the nearest integer
  const double t = x * kInvLn2 + kShift;
  const double n = t - kShift;
  const double r = (x - n * kLn2Hi) - n * kLn2Lo;
  double p = 1.0 / 6227020800.0;  // 1/13!
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  // t = 1.5 * 2^52 + n exactly, so its bit pattern minus that of 1.5 * 2^52 is n
  // (64-bit integer lanes only, which keeps the loop vectorisable).
  std::uint64_t t_bits, shift_bits;
  std::memcpy(&t_bits, &t, sizeof t_bits);
  std::memcpy(&shift_bits, &kShift, sizeof shift_bits);
  const std::uint64_t scale_bits = (t_bits - shift_bits + 1023u) << 52;
  double scale;
  std::memcpy(&scale, &scale_bits, sizeof scale);
  return p * scale;
}

inline double tanhSmall(double x) {  // |x| <= 0.625
  const double z = x * x;
  const double P = (-9.64399179425052238628e-1 * z - 9.92877231001918586564e1) * z - 1.61468768441708447952e3;
  const double Q = ((z + 1.12811678491632931402e2) * z + 2.23548839060100448583e3) * z + 4.84406305325125486048e3;
  return x + x * z * (P / Q);
}

inline double tanhLarge(double x) {  // |x| > 0.625; tanh(20) rounds to 1, so clamp there
  const double ax = std::fabs(x);
  const double e = expKernel(2.0 * (ax < 20.0 ? ax : 20.0));
  return std::copysign(1.0 - 2.0 / (e + 1.0), x);
}

inline double tanhKernel(double x) { return (x <= 0.625 && x >= -0.625) ? tanhSmall(x) : tanhLarge(x); }

/// In place over n contiguous values. Three straight-line passes per chunk
/// (both branches, then a select) so that GCC and Clang vectorise them
/// (with -fno-trapping-math, set on riskplan_core).
inline void tanhInPlace(double* v, long n) {
  constexpr long kChunk = 64;
  double small[kChunk], large[kChunk];
  for (long start = 0; start < n; start += kChunk) {
    const long m = n - start < kChunk ? n - start : kChunk;
    double* x = v + start;
    for (long i = 0; i < m; ++i) small[i] = tanhSmall(x[i]);
    for (long i = 0; i < m; ++i) large[i] = tanhLarge(x[i]);
    for (long i = 0; i < m; ++i) {
      const double a = small[i], b = large[i], xi = x[i];
      x[i] = (xi <= 0.625 && xi >= -0.625) ? a : b;
    }
  }
}

}  // namespace riskplan::dynamics
