// sin and cos of one angle together, branch-free and vectorisable (plain
// C++17, no table), for the rollouts' heading terms: glibc's sin and cos are
// separate scalar calls of ~15 ns each, a tenth of an ensemble edge.
//
//   n = round(x / (pi/2)), r = x - n pi/2 by a three-part Cody-Waite split of
//   pi/2 (exact products for |n| < 2^26), so |r| <= pi/4;
//   sin r = r + r^3 S(r^2), cos r = 1 - r^2/2 + r^4 C(r^2), with the degree-5
//   minimax polynomials S and C of Cephes (Moshier) on [-pi/4, pi/4];
//   the quadrant n mod 4 swaps and negates them.
// Valid for |x| <= 1e7 rad (headings here are a few turns at most);
// tests/cpp/test_trig_kernel holds it to 2.3e-16 absolute of std::sin and
// std::cos on |x| <= 100 and to 1e-15 on |x| <= 1e7.
#pragma once

#include <cstdint>
#include <cstring>

#include "riskplan/dynamics/tanh_kernel.hpp"  // RISKPLAN_KERNEL_INLINE

namespace riskplan::dynamics {

RISKPLAN_KERNEL_INLINE void sinCosKernel(double x, double* sin_out, double* cos_out) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2Hi = 1.57079625129699707031e+00;   // 2 * Cephes DP1
  constexpr double kPio2Mid = 7.54978941586159635335e-08;  // 2 * Cephes DP2
  constexpr double kPio2Lo = 5.39030285815811905290e-15;   // 2 * Cephes DP3
  constexpr double kShift = 6755399441055744.0;            // 1.5 * 2^52
  const double t = x * kTwoOverPi + kShift;
  const double n = t - kShift;
  const double r = ((x - n * kPio2Hi) - n * kPio2Mid) - n * kPio2Lo;
  const double z = r * r;
  const double S = ((((1.58962301576546568060e-10 * z - 2.50507477628578072866e-8) * z + 2.75573136213857245213e-6) * z -
                     1.98412698295895385996e-4) * z + 8.33333333332211858878e-3) * z - 1.66666666666666307295e-1;
  const double C = ((((-1.13585365213876817300e-11 * z + 2.08757008419747316778e-9) * z - 2.75573141792967388112e-7) * z +
                     2.48015872888517045348e-5) * z - 1.38888888888730564116e-3) * z + 4.16666666666665929218e-2;
  const double s = r + r * z * S;
  const double c = (1.0 - 0.5 * z) + z * z * C;
  // quadrant q = n mod 4 from the low bits of t (t = 1.5 * 2^52 + n exactly)
  std::uint64_t t_bits;
  std::memcpy(&t_bits, &t, sizeof t_bits);
  const std::uint64_t q = t_bits & 3u;
  const bool swap = (q & 1u) != 0;
  const double sin_abs = swap ? c : s, cos_abs = swap ? s : c;
  *sin_out = (q & 2u) ? -sin_abs : sin_abs;
  *cos_out = ((q + 1u) & 2u) ? -cos_abs : cos_abs;
}

}  // namespace riskplan::dynamics
