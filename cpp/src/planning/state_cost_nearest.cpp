#include "riskplan/planning/state_cost_nearest.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "riskplan/planning/tracking_controller.hpp"

namespace riskplan::planning {
namespace {

using geometry::kPi;
constexpr double kSlack = 1e-9;  // m: lower bounds are lowered by this against rounding
constexpr int kHeadingBins = 8;
constexpr int kSpeedBins = 4;

}  // namespace

double stateDistance(const dynamics::State& a, const dynamics::State& b, const StateDistanceWeights& w) {
  const double dx = a[0] - b[0], dy = a[1] - b[1];
  const double dth = w.heading * wrapAngle(a[2] - b[2]);
  const double dv = w.velocity * (a[3] - b[3]);
  const double dw = w.yaw_rate * (a[4] - b[4]);
  return std::sqrt(dx * dx + dy * dy + dth * dth + dv * dv + dw * dw);
}

StateCostNearest::StateCostNearest(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                                   const StateDistanceWeights& weights, double v_lo, double v_hi)
    : lo_(lo), hi_(hi), w_(weights), v_lo_(v_lo), v_hi_(v_hi) {
  if (!(v_hi > v_lo) || !std::isfinite(v_lo) || !std::isfinite(v_hi))
    throw std::invalid_argument("StateCostNearest: expected a finite speed range with v_hi > v_lo");
  if (!(hi.array() > lo.array()).all() || !lo.allFinite() || !hi.allFinite())
    throw std::invalid_argument("StateCostNearest: expected a finite box with hi > lo");
  if (!(w_.heading >= 0.0 && w_.velocity >= 0.0 && w_.yaw_rate >= 0.0))
    throw std::invalid_argument("StateCostNearest: distance weights must be >= 0");
}

void StateCostNearest::clear() {
  x_.clear();
  cost_.clear();
  pruned_.clear();
  cells_.clear();
  nx_ = ny_ = 0;
  built_for_ = 0;
}

double StateCostNearest::distance(int i, const dynamics::State& xs, bool bounded, double cs,
                                  double cost_weight) const {
  double d = stateDistance(x_[i], xs, w_);
  if (bounded) d += cost_weight * std::max(0.0, cost_[i] - cs);
  return d;
}

int StateCostNearest::nearestLinear(const dynamics::State& xs, bool bounded, double cs, double cost_weight) const {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int i = 0; i < size(); ++i) {
    if (pruned_[i]) continue;
    const double d = distance(i, xs, bounded, cs, cost_weight);
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

int StateCostNearest::headingBin(double theta) const {
  if (nth_ == 1) return 0;
  const int b = static_cast<int>(std::floor((wrapAngle(theta) + kPi) * (nth_ / (2.0 * kPi))));
  return std::clamp(b, 0, nth_ - 1);
}

int StateCostNearest::speedBin(double v) const {
  if (nv_ == 1) return 0;
  const double f = (v - v_lo_) / (v_hi_ - v_lo_) * nv_;
  if (!(f >= 0.0)) return 0;  // below the range, or NaN
  return std::min(static_cast<int>(f), nv_ - 1);
}

int StateCostNearest::cellX(double x) const {
  return std::clamp(static_cast<int>(std::floor((x - lo_[0]) / side_)), 0, nx_ - 1);
}

int StateCostNearest::cellY(double y) const {
  return std::clamp(static_cast<int>(std::floor((y - lo_[1]) / side_)), 0, ny_ - 1);
}

void StateCostNearest::insert(int i) {
  const std::size_t xy = static_cast<std::size_t>(cellY(x_[i][1])) * nx_ + cellX(x_[i][0]);
  cells_[(xy * nth_ + headingBin(x_[i][2])) * nv_ + speedBin(x_[i][3])].push_back(i);
}

void StateCostNearest::rebuild() {
  const int n = size();
  nth_ = w_.heading > 0.0 ? kHeadingBins : 1;
  nv_ = w_.velocity > 0.0 ? kSpeedBins : 1;
  const double area = (hi_[0] - lo_[0]) * (hi_[1] - lo_[1]);
  const double xy_cells = std::max(1.0, 2.0 * n / (kNodesPerCell * nth_ * nv_));  // sized for the doubled tree
  side_ = std::sqrt(area / xy_cells);
  nx_ = std::max(1, static_cast<int>(std::ceil((hi_[0] - lo_[0]) / side_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((hi_[1] - lo_[1]) / side_)));
  cells_.assign(static_cast<std::size_t>(nx_) * ny_ * nth_ * nv_, {});
  for (int i = 0; i < n; ++i) insert(i);
  built_for_ = n;
}

void StateCostNearest::add(const dynamics::State& x, double cost) {
  x_.push_back(x);
  cost_.push_back(cost);
  pruned_.push_back(0);
  const int n = size();
  if (n < kLinearBelow) return;
  if (built_for_ == 0 || n >= 2 * built_for_)
    rebuild();
  else
    insert(n - 1);
}

void StateCostNearest::prune(int i) {
  if (i < 0 || i >= size()) throw std::invalid_argument("StateCostNearest::prune: no node " + std::to_string(i));
  pruned_[i] = 1;
}

void StateCostNearest::headingBounds(double th, double* out) const {
  // the weighted angular gap from th to each bin's arc (0 for its own bin)
  if (nth_ <= 1) return;
  const double bin_width = 2.0 * kPi / nth_;
  const int own = headingBin(th);
  for (int b = 0; b < nth_; ++b) {
    if (b == own) continue;
    const double a0 = -kPi + b * bin_width, a1 = a0 + bin_width;
    const double gap = std::min(std::abs(wrapAngle(th - a0)), std::abs(wrapAngle(th - a1)));
    out[b] = std::max(0.0, w_.heading * gap - kSlack);
  }
}

void StateCostNearest::speedBounds(double v, double* out) const {
  // the weighted gap from v to each bin (the outer bins extend to infinity)
  if (nv_ <= 1) return;
  const double width = (v_hi_ - v_lo_) / nv_;
  for (int b = 0; b < nv_; ++b) {
    const double lo = b == 0 ? -std::numeric_limits<double>::infinity() : v_lo_ + b * width;
    const double hi = b == nv_ - 1 ? std::numeric_limits<double>::infinity() : v_lo_ + (b + 1) * width;
    out[b] = std::max(0.0, w_.velocity * std::max({0.0, lo - v, v - hi}) - kSlack);
  }
}

int StateCostNearest::nearest(const dynamics::State& xs, bool bounded, double cs, double cost_weight) const {
  if (built_for_ == 0) return nearestLinear(xs, bounded, cs, cost_weight);
  const double px = xs[0], py = xs[1];
  const int cx = cellX(px), cy = cellY(py);
  double bin_bound[kHeadingBins] = {0.0};
  headingBounds(wrapAngle(xs[2]), bin_bound);
  double speed_bound[kSpeedBins] = {0.0};
  speedBounds(xs[3], speed_bound);
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  auto visit = [&](int ix, int iy) {
    const double x0 = lo_[0] + ix * side_, y0 = lo_[1] + iy * side_;
    const double gx = std::max({0.0, x0 - px, px - (x0 + side_)});
    const double gy = std::max({0.0, y0 - py, py - (y0 + side_)});
    const double gxy2 = gx * gx + gy * gy;
    if (std::sqrt(gxy2) - kSlack > best_d) return;
    const std::size_t base = (static_cast<std::size_t>(iy) * nx_ + ix) * nth_;
    for (int bt = 0; bt < nth_; ++bt) {
      const double g2 = gxy2 + bin_bound[bt] * bin_bound[bt];
      if (std::sqrt(g2) - kSlack > best_d) continue;
      for (int bv = 0; bv < nv_; ++bv) {
        if (std::sqrt(g2 + speed_bound[bv] * speed_bound[bv]) - kSlack > best_d) continue;
        for (const int i : cells_[(base + bt) * nv_ + bv]) {
          if (pruned_[i]) continue;
          const double d = distance(i, xs, bounded, cs, cost_weight);
          if (d < best_d || (d == best_d && i < best)) {
            best_d = d;
            best = i;
          }
        }
      }
    }
  };
  const int max_ring = std::max({cx, nx_ - 1 - cx, cy, ny_ - 1 - cy});
  for (int r = 0; r <= max_ring; ++r) {
    // every cell of ring r is at least (r - 1) cells away in x or in y
    if (r >= 1 && (r - 1) * side_ - kSlack > best_d) break;
    const int x_lo = cx - r, x_hi = cx + r, y_lo = cy - r, y_hi = cy + r;
    for (int ix = std::max(0, x_lo); ix <= std::min(nx_ - 1, x_hi); ++ix) {
      if (y_lo >= 0) visit(ix, y_lo);
      if (r > 0 && y_hi < ny_) visit(ix, y_hi);
    }
    for (int iy = std::max(0, y_lo + 1); iy <= std::min(ny_ - 1, y_hi - 1); ++iy) {
      if (x_lo >= 0) visit(x_lo, iy);
      if (r > 0 && x_hi < nx_) visit(x_hi, iy);
    }
  }
  return best;
}

}  // namespace riskplan::planning
