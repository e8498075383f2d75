// Empirical conditional value-at-risk of a finite, equally weighted sample:
// the mean of the worst alpha-fraction (upper tail), with a fractional atom
// when alpha * M is not an integer:
//
//   CVaR_alpha(v) = (1 / (alpha M)) [ sum_{j < floor(alpha M)} v_(j) + (alpha M - floor(alpha M)) v_(floor(alpha M)) ]
//
// with v_(0) >= v_(1) >= ... sorted in decreasing order. This equals the
// Rockafellar-Uryasev value min_tau { tau + (1 / (alpha M)) sum_m (v_m - tau)_+ }.
#pragma once

#include <Eigen/Core>

namespace riskplan::risk {

/// alpha in (0, 1]; `values` (M,), M >= 1. Throws std::invalid_argument otherwise.
/// `scratch` is reordered (partial sort); pass a copy if the order matters.
double empiricalCvar(Eigen::Ref<Eigen::VectorXd> scratch, double alpha);

/// Convenience overload that copies.
double empiricalCvar(const Eigen::VectorXd& values, double alpha);

}  // namespace riskplan::risk
