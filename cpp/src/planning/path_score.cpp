#include "riskplan/planning/path_score.hpp"

#include <stdexcept>
#include <string>

namespace riskplan::planning {

PathScore scorePath(const PlanningProblem& problem, const AoRrtOptions& o,
                    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>& controls,
                    const Eigen::Ref<const Eigen::VectorXi>& substeps) {
  if (controls.rows() != substeps.size())
    throw std::invalid_argument("scorePath: expected one substep count per control, got " +
                                std::to_string(substeps.size()) + " for " + std::to_string(controls.rows()));
  EdgeEvaluator evaluator(problem, o.control, o.alpha);
  PathScore score;
  score.valid = true;
  const Eigen::Index K = controls.rows();
  score.states.resize(K + 1, 5);
  score.states.row(0) = problem.start.transpose();
  State x = problem.start;
  Trajectory ref;
  EnsembleResult ens;
  const double dt = problem.model.params().dt;
  for (Eigen::Index k = 0; k < K; ++k) {
    const Control u = controls.row(k).transpose();
    const int n = substeps[k];
    if (n < 1) throw std::invalid_argument("scorePath: edge " + std::to_string(k) + " has no substeps");
    score.valid = evaluator.reference(x, u, n, ref) && score.valid;
    const double T = n * dt;
    const double effort = controlEffort(o.control, u, T);
    double cvar = 0.0;
    if (ref.rows() == n + 1) {
      evaluator.track(ref, u, ens);
      cvar = ens.cvar;
    }
    score.effort += effort;
    score.cvar_sum += cvar;
    const double unknown_m = problem.unknown->lengthInside(ref);
    score.unknown_m += unknown_m;
    score.cost += edgeCost(o, u, T, cvar, unknown_m);
    x = ref.bottomRows<1>().transpose();
    score.states.row(k + 1) = x.transpose();
    if (ref.rows() != n + 1) {  // stopped at an invalid substep: the rest cannot be replayed
      score.states.conservativeResize(k + 2, 5);
      return score;
    }
  }
  score.reaches_goal = problem.inGoal(x);
  return score;
}

}  // namespace riskplan::planning
