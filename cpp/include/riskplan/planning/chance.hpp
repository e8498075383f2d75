// The chance constraint of AO-RRT (CC-RRT's, on the paper's obstacle model):
// the nominal boundary risk of a path,
//
//     P_nom = 1 - prod_i Phi(c_i / sigma_i),
//
// with c_i the smallest rover-disc clearance (m) of the path's nominal
// reference substeps to obstacle i, and sigma_i that obstacle's boundary
// uncertainty: the probability that some boundary, displaced once by
// N(0, sigma_i^2) as the Monte Carlo draws it, reaches the nominal path. It
// is collision_probability (collision_probability.hpp) with the tracking
// error switched off. Tracking error only adds to it: Phi(-c / sigma) is
// convex in c for c >= 0, so a zero-mean deviation about the reference raises
// each obstacle's term on average (Jensen). A branch whose P_nom already
// exceeds the bound (AoRrtOptions::chance_bound) can therefore not meet it, and AO-RRT prunes it;
// the planner spends its iterations on routes that can.
//
// P_nom of a path is exact from per-edge summaries: the minimum over the path
// of each obstacle's clearance is the minimum of the edges' minima. An edge
// keeps the obstacles within kNearSigmas of their sigma (farther ones add
// less than 1e-9 each).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "riskplan/risk/risk_fields.hpp"

namespace riskplan::planning {

/// Obstacles beyond this many of their sigmas from a path are left out of its P_nom (Phi(-6) = 1e-9).
inline constexpr double kNearSigmas = 6.0;

/// One obstacle near a path: its index in the field and the path's smallest rover-disc clearance to it (m).
struct NearClearance {
  int obstacle;
  double clearance;
};

/// The obstacles within kNearSigmas sigma of the positions (rows of `xy`, (N, >= 2), m), sorted by index.
std::vector<NearClearance> nearClearances(const risk::ObstacleField& field,
                                          const Eigen::Ref<const Eigen::MatrixXd>& xy);
/// The summary of a path made of two parts: each obstacle's smaller clearance, sorted by index.
std::vector<NearClearance> mergeNear(const std::vector<NearClearance>& a, const std::vector<NearClearance>& b);
/// P_nom = 1 - prod_i Phi(c_i / sigma_i) of a summary (header comment).
double nominalRisk(const risk::ObstacleField& field, const std::vector<NearClearance>& near);
/// P_nom of the positions (rows of `xy`, (N, >= 2), m).
double nominalRisk(const risk::ObstacleField& field, const Eigen::Ref<const Eigen::MatrixXd>& xy);

}  // namespace riskplan::planning
