// Nearest-neighbour search for AO-RRT in the state-cost space, with Hauser's
// one-sided distance (not a metric, so no metric tree applies):
//
//   d(node, sample) = d_X(x, x_s) + cost_weight * max(0, c - c_s)   (only once a bound c_s exists)
//   d_X^2 = dx^2 + dy^2 + (w_th wrap(dtheta))^2 + (w_v dv)^2 + (w_om domega)^2
//
// Nodes are bucketed in a uniform grid over position (x, y), heading bins and
// forward-speed bins. Every term of d is >= 0, so the distance from the
// sample to a cell's (x, y) box, combined with the weighted gaps to its
// heading and speed bins, bounds d from below for every node in the cell. The search visits (x, y) cells in rings
// of growing Chebyshev radius around the sample's cell, skips cells and bins
// whose bound exceeds the best distance so far, and stops when a whole ring
// is beyond it. The answer is exactly the linear scan's: the smallest d, ties
// going to the lowest index (bounds are lowered by 1e-9 m against rounding).
// The grid is rebuilt, finer, each time the tree doubles (about four nodes
// per cell), so an insertion costs O(1) amortised and a query visits a
// bounded number of cells; below 256 nodes the linear scan is used.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "riskplan/dynamics/rover_model.hpp"

namespace riskplan::planning {

/// Weights of d_X (AoRrtOptions' heading_weight m/rad, velocity_weight s, yaw_rate_weight m s/rad).
struct StateDistanceWeights {
  double heading = 0.3;
  double velocity = 0.5;
  double yaw_rate = 0.1;
};

/// d_X(a, b), metres.
double stateDistance(const dynamics::State& a, const dynamics::State& b, const StateDistanceWeights& w);

class StateCostNearest {
 public:
  /// Positions are expected in the box [lo, hi] (metres) and forward speeds in
  /// [v_lo, v_hi] (m/s), the range the speed bins split; nodes outside either
  /// are still found (the outer cells and bins extend to infinity).
  StateCostNearest(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, const StateDistanceWeights& weights,
                   double v_lo = -1.0, double v_hi = 1.0);

  /// Adds a node; its index is the number of nodes added before it.
  void add(const dynamics::State& x, double cost);
  /// Excludes node i from every later query.
  void prune(int i);
  void clear();
  int size() const { return static_cast<int>(cost_.size()); }

  /// Index of the nearest unpruned node to (xs, cs), or -1 if none. With
  /// bounded = false the cost term is left out (no solution yet).
  int nearest(const dynamics::State& xs, bool bounded, double cs, double cost_weight) const;
  /// The same answer by a linear scan over every node (the reference of the tests).
  int nearestLinear(const dynamics::State& xs, bool bounded, double cs, double cost_weight) const;

  const StateDistanceWeights& weights() const { return w_; }

 private:
  static constexpr int kLinearBelow = 256;
  static constexpr int kNodesPerCell = 4;
  int headingBin(double theta) const;
  int speedBin(double v) const;
  int cellX(double x) const;
  int cellY(double y) const;
  void rebuild();
  void insert(int i);
  double distance(int i, const dynamics::State& xs, bool bounded, double cs, double cost_weight) const;
  /// Lower bounds on the weighted heading (speed) part of the distance from a query to any node of each
  /// heading (speed) bin, into out[0 .. nth_) (out[0 .. nv_)).
  void headingBounds(double theta, double* out) const;
  void speedBounds(double v, double* out) const;

  Eigen::Vector2d lo_, hi_;
  StateDistanceWeights w_;
  std::vector<dynamics::State> x_;
  std::vector<double> cost_;
  std::vector<char> pruned_;
  double v_lo_, v_hi_;
  // the grid: cells_[(((iy * nx_) + ix) * nth_ + b_theta) * nv_ + b_v] holds node indices in insertion order
  int nx_ = 0, ny_ = 0, nth_ = 1, nv_ = 1;
  double side_ = 0.0;
  int built_for_ = 0;
  std::vector<std::vector<int>> cells_;
};

}  // namespace riskplan::planning
