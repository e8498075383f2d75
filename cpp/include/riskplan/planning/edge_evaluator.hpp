// One AO-RRT edge: the open-loop reference under the nominal + residual
// model, and its closed-loop tracking under every disturbance of M.
//
// Reference: the held control u for n substeps of RK4 (step dt) from x0 with
// w = 0. Valid when every reference substep is inside the workspace,
// collision-free (FCL) and, with a clearance margin > 0, at least that far
// from every nominal obstacle (PlanningProblem::isValid).
//
// Ensemble: for each disturbance w_m of M, the rover starts at x0 and, at
// each substep i, the Kanayama controller compares its state with reference
// substep i, computes the (clipped) tracking command, and the model advances
// one RK4 step under w_m. All M rollouts advance together in
// structure-of-arrays form (5 x M states, one batched network pass per RK4
// stage).
//
// Per-scenario soft violation (m s): v_m = sum_{i=1..n} max(0, -RiskSDF(p_{m,i}; alpha)) dt,
// the time integral of how far the tracked rover intrudes into the CVaR-
// inflated obstacles. Edge risk = CVaR_alpha(v_1..v_M) (risk/cvar.hpp).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "riskplan/planning/problem.hpp"
#include "riskplan/planning/tracking_controller.hpp"

namespace riskplan::planning {

using Trajectory = Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor>;  ///< (n + 1, 5)

struct EnsembleResult {
  Eigen::VectorXd violation;   ///< (M,) per-scenario violation v_m (m s)
  double cvar = 0.0;           ///< CVaR_alpha of violation (m s)
  double spread = 0.0;         ///< m: the farthest any tracked rollout's position strays from the reference's
  /// Tracked states, only when requested: scenario m, substep i at row m * (n + 1) + i; (M (n + 1), 5).
  Trajectory tracked;
};

class EdgeEvaluator {
 public:
  /// `clearance_margin` (m): the margin reference() holds; 0 (scoring a given path) checks contact only.
  EdgeEvaluator(const PlanningProblem& problem, const ControlOptions& gains, double alpha,
                double clearance_margin = 0.0);

  /// The open-loop reference into `out` ((n + 1) x 5). Returns false, with
  /// `out` holding the valid prefix, at the first invalid substep.
  bool reference(const State& x0, const Control& u, int n, Trajectory& out) const;

  /// Track `ref` (from reference()) with feed-forward u under all of M.
  void track(const Trajectory& ref, const Control& u, EnsembleResult& out, bool keep_states = false);

  double alpha() const { return alpha_; }
  double kappa() const { return kappa_; }

 private:
  void derivative(const Eigen::Matrix<double, 5, Eigen::Dynamic>& S, const Eigen::Matrix<double, 2, Eigen::Dynamic>& U,
                  Eigen::Matrix<double, 5, Eigen::Dynamic>& dS);

  const PlanningProblem& problem_;
  ControlOptions gains_;
  double alpha_;
  double kappa_;
  double margin_;
  // workspace (sized once)
  Eigen::Matrix<double, 4, Eigen::Dynamic> phi_;
  Eigen::Matrix<double, 5, Eigen::Dynamic> S_, K1_, K2_, K3_, K4_, T_;
  Eigen::Matrix<double, 2, Eigen::Dynamic> U_;
  Eigen::VectorXd scratch_;
};

}  // namespace riskplan::planning
