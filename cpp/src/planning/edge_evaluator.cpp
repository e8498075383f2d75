#include "riskplan/planning/edge_evaluator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "riskplan/dynamics/sincos_kernel.hpp"
#include "riskplan/risk/cvar.hpp"

namespace riskplan::planning {

EdgeEvaluator::EdgeEvaluator(const PlanningProblem& problem, const ControlOptions& gains, double alpha,
                             double clearance_margin)
    : problem_(problem), gains_(gains), alpha_(alpha), kappa_(risk::cvarKappa(alpha)), margin_(clearance_margin) {
  const Eigen::Index M = problem.disturbances.cols();
  phi_.resize(4, M);
  for (auto* m : {&S_, &K1_, &K2_, &K3_, &K4_, &T_}) m->resize(5, M);
  U_.resize(2, M);
  scratch_.resize(M);
}

bool EdgeEvaluator::reference(const State& x0, const Control& u, int n, Trajectory& out) const {
  if (n < 1) throw std::invalid_argument("edge: expected at least 1 substep, got " + std::to_string(n));
  dynamics::requireFinite("edge reference: x0", x0);
  dynamics::requireFinite("edge reference: u", u);
  out.resize(n + 1, 5);
  out.row(0) = x0.transpose();
  State x = x0;
  const dynamics::Disturbance zero = dynamics::Disturbance::Zero();
  for (int i = 1; i <= n; ++i) {
    x = problem_.model.step(x, u, zero);
    out.row(i) = x.transpose();
    if (!x.allFinite()) throw std::invalid_argument("edge reference: the rollout diverged (a non-finite state)");
    if (!problem_.isValid(x.head<2>(), margin_)) {
      out.conservativeResize(i + 1, 5);
      return false;
    }
  }
  return true;
}

void EdgeEvaluator::derivative(const Eigen::Matrix<double, 5, Eigen::Dynamic>& S,
                               const Eigen::Matrix<double, 2, Eigen::Dynamic>& U,
                               Eigen::Matrix<double, 5, Eigen::Dynamic>& dS) {
  // One lane per disturbance; every lane is independent, so the CPU overlaps
  // them. Same arithmetic per lane as RoverModel::derivative.
  const auto& p = problem_.model.params();
  const auto& net = problem_.model.residual();
  const double inv_tau_v = 1.0 / p.tau_v, inv_tau_omega = 1.0 / p.tau_omega;
  const double* w_grid = problem_.disturbances.data();  // (2, M) column-major: w_m = (w_grid[2m], w_grid[2m+1])
  const Eigen::Index M = S.cols();
  net.phiLanes(S.data() + 3, 5, M, phi_.data());
  for (Eigen::Index m = 0; m < M; ++m) {
    const double* s = S.col(m).data();
    const double* ph = phi_.col(m).data();
    const double u0 = U(0, m), u1 = U(1, m);
    double* d = dS.col(m).data();
    double sin_th, cos_th;
    dynamics::sinCosKernel(s[2], &sin_th, &cos_th);
    d[0] = s[3] * cos_th;
    d[1] = s[3] * sin_th;
    d[2] = s[4];
    d[3] = (u0 - s[3]) * inv_tau_v + (ph[0] * u0 + ph[1] * u1) + w_grid[2 * m];
    d[4] = (u1 - s[4]) * inv_tau_omega + (ph[2] * u0 + ph[3] * u1) + w_grid[2 * m + 1];
  }
}

void EdgeEvaluator::track(const Trajectory& ref, const Control& u, EnsembleResult& out, bool keep_states) {
  const Eigen::Index M = problem_.disturbances.cols();
  if (ref.rows() < 2)
    throw std::invalid_argument("track: expected a reference of at least 2 rows (1 substep), got " +
                                std::to_string(ref.rows()));
  const int n = static_cast<int>(ref.rows()) - 1;
  dynamics::requireFinite("track: reference", ref);
  dynamics::requireFinite("track: u", u);
  const auto& p = problem_.model.params();
  const double h = p.dt, half = 0.5 * h, sixth = h / 6.0;
  out.violation.setZero(M);
  out.spread = 0.0;
  for (Eigen::Index m = 0; m < M; ++m) S_.col(m) = ref.row(0).transpose();
  if (keep_states) {
    out.tracked.resize(M * (n + 1), 5);
    for (Eigen::Index m = 0; m < M; ++m) out.tracked.row(m * (n + 1)) = ref.row(0);
  }
  const Eigen::Index len = 5 * M;
  double* S = S_.data();
  double* T = T_.data();
  const double *k1 = K1_.data(), *k2 = K2_.data(), *k3 = K3_.data(), *k4 = K4_.data();
  for (int i = 0; i < n; ++i) {
    for (Eigen::Index m = 0; m < M; ++m) {
      const Eigen::Vector2d c = kanayamaCommand(gains_, S_(0, m), S_(1, m), S_(2, m), ref(i, 0), ref(i, 1), ref(i, 2),
                                                u[0], u[1]);
      U_(0, m) = std::clamp(c[0], p.v_cmd_min, p.v_cmd_max);
      U_(1, m) = std::clamp(c[1], p.omega_cmd_min, p.omega_cmd_max);
    }
    // RK4 over all lanes at once; the stage sums are flat loops over 5 M values.
    derivative(S_, U_, K1_);
    for (Eigen::Index j = 0; j < len; ++j) T[j] = S[j] + half * k1[j];
    derivative(T_, U_, K2_);
    for (Eigen::Index j = 0; j < len; ++j) T[j] = S[j] + half * k2[j];
    derivative(T_, U_, K3_);
    for (Eigen::Index j = 0; j < len; ++j) T[j] = S[j] + h * k3[j];
    derivative(T_, U_, K4_);
    for (Eigen::Index j = 0; j < len; ++j) S[j] += sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    double spread2 = 0.0;
    for (Eigen::Index m = 0; m < M; ++m) {
      const double f = problem_.field->riskSdfWithKappa(S_.col(m).head<2>(), kappa_);
      if (f < 0.0) out.violation[m] += -f * h;
      const double ex = S_(0, m) - ref(i + 1, 0), ey = S_(1, m) - ref(i + 1, 1);
      spread2 = std::max(spread2, ex * ex + ey * ey);
      if (keep_states) out.tracked.row(m * (n + 1) + i + 1) = S_.col(m).transpose();
    }
    out.spread = std::max(out.spread, std::sqrt(spread2));
  }
  if (!out.violation.allFinite() || !S_.allFinite())
    throw std::invalid_argument("track: the tracked rollouts diverged (non-finite states)");
  scratch_ = out.violation;
  out.cvar = risk::empiricalCvar(Eigen::Ref<Eigen::VectorXd>(scratch_), alpha_);
}

}  // namespace riskplan::planning
