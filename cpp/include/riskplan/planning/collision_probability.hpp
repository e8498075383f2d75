// The probability that a plan collides when a rover tracks it, under the
// model riskplan's Monte Carlo validation uses (riskplan.evaluation.montecarlo),
// computed without sampling.
//
// Model. Each obstacle's boundary is displaced by delta_i ~ N(0, sigma_i),
// once per run and independently across obstacles. The rover tracks the
// plan's dense reference with the Kanayama controller and slip-adjusted
// feed-forward (slipAdjustedFeedforward), one command per reference row. Its
// deviation from the plan comes from the disturbance that persists along the
// run, w. The sustained set (TrackingSpread) bounds w per axis at its
// confidence, w_j in [lo_j, hi_j] = c_j -+ q_j, and w is taken Gaussian per
// axis with that interval as its central interval: sigma_w,j = q_j / z with
// z = Phi^-1((1 + confidence) / 2).
//
// Computation. Gauss-style quadrature over w on an n_linear x n_angular grid
// of nodes spanning the box, with weights proportional to the Gaussian
// density at each node (normalised to 1). For each node w_m the reference is
// tracked in closed loop on the learned model under constant w_m, at every
// reference row; c_{m,i} = min over the rows of the tracked rover disc's
// clearance to obstacle i (m). Then
//
//   P_m = 1 - prod_i Phi(c_{m,i} / sigma_i)     (a run collides when some delta_i > c_{m,i})
//   P   = sum_m weight_m P_m.
//
// The tracking outcome is shared by all obstacles of a run (inside the sum),
// the boundary displacements are independent (the product). The Monte Carlo
// checks the same rows. Cost: M closed-loop rollouts of the reference and
// M x rows x obstacles clearances, a few milliseconds.
//
// Twin of the feed-forward: riskplan.evaluation.montecarlo calls
// slipAdjustedFeedforward through the bindings (no Python copy).
#pragma once

#include <Eigen/Core>

#include "riskplan/planning/problem.hpp"
#include "riskplan/planning/tracking_controller.hpp"

namespace riskplan::planning {

/// Rows [t, x, y, theta, v_x, omega] (T, 6), every row one model step dt apart.
using DenseTrajectory = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;

/// The bound on the persistent disturbance, and the quadrature grid over it.
struct TrackingSpread {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  ///< c: (m/s^2, rad/s^2)
  Eigen::Vector2d linear = Eigen::Vector2d::Zero();  ///< [lo, hi], m/s^2
  Eigen::Vector2d angular = Eigen::Vector2d::Zero(); ///< [lo, hi], rad/s^2
  double confidence = 0.95;                          ///< per-axis coverage of the interval, in (0, 1)
  int n_linear = 3, n_angular = 3;                   ///< quadrature nodes per axis (>= 1)
  double window_s = 0.0;                             ///< the averaging window it was calibrated on (0: M's box)

  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

struct CollisionProbability {
  double probability = 0.0;          ///< P, the weighted mean over the nodes
  double worst = 0.0;                ///< max_m P_m: the plan as tracked under the sustained set's worst node
  Eigen::Matrix2Xd nodes;            ///< (2, M) node disturbances (l, e)
  Eigen::VectorXd weights;           ///< (M,), sum 1
  Eigen::VectorXd node_probability;  ///< (M,) P_m
  Eigen::MatrixXd clearance;         ///< (M, obstacles) c_{m,i}, m
};

/// Feed-forward command per reference row (T, 2): the row's velocity (v_x, omega) divided by the learned
/// steady-state gain g(v) = 1 + tau Phi(v)_ii, clipped to [0.3, 3]. At rest v = u + tau Phi(v) u, so
/// u = v / g(v) holds the velocity the plan moves at, slip included (the paper's slip-adjusted feed-forward).
Eigen::MatrixX2d slipAdjustedFeedforward(const dynamics::RoverModel& model, const Eigen::Ref<const DenseTrajectory>& dense);

/// The closed-loop rollout of `dense` under constant disturbance w: (T, 5) states at the reference rows.
Eigen::Matrix<double, Eigen::Dynamic, 5> trackReference(const dynamics::RoverModel& model, const ControlOptions& gains,
                                                        const Eigen::Ref<const DenseTrajectory>& dense,
                                                        const Eigen::MatrixX2d& feedforward,
                                                        const dynamics::Disturbance& w);

/// P(collision) of `dense` (T >= 2 rows, spaced by the model's dt) on `problem`'s obstacle field (header comment).
CollisionProbability collisionProbability(const PlanningProblem& problem, const ControlOptions& gains,
                                          const Eigen::Ref<const DenseTrajectory>& dense, const TrackingSpread& spread);

}  // namespace riskplan::planning
