#include "riskplan/planning/edge_evaluator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "riskplan/risk/cvar.hpp"

namespace riskplan::planning {

EdgeEvaluator::EdgeEvaluator(const PlanningProblem& problem, const TrackingGains& gains, double alpha)
    : problem_(problem), gains_(gains), alpha_(alpha), kappa_(risk::cvarKappa(alpha)) {
  const Eigen::Index M = problem.disturbances.cols();
  phi_.resize(4, M);
  for (auto* m : {&S_, &K1_, &K2_, &K3_, &K4_, &T_}) m->resize(5, M);
  U_.resize(2, M);
  scratch_.resize(M);
}

bool EdgeEvaluator::reference(const State& x0, const Control& u, int n, Trajectory& out) const {
  if (n < 1) throw std::invalid_argument("edge: expected at least 1 substep, got " + std::to_string(n));
  out.resize(n + 1, 5);
  out.row(0) = x0.transpose();
  State x = x0;
  const dynamics::Disturbance zero = dynamics::Disturbance::Zero();
  for (int i = 1; i <= n; ++i) {
    x = problem_.model.step(x, u, zero);
    out.row(i) = x.transpose();
    if (!problem_.checker->isValid(x.head<2>())) {
      out.conservativeResize(i + 1, 5);
      return false;
    }
  }
  return true;
}

void EdgeEvaluator::derivative(const Eigen::Matrix<double, 5, Eigen::Dynamic>& S,
                               const Eigen::Matrix<double, 2, Eigen::Dynamic>& U,
                               Eigen::Matrix<double, 5, Eigen::Dynamic>& dS) {
  const auto& p = problem_.model.params();
  const auto& W = problem_.disturbances;
  problem_.model.residual().phiBatch(S.middleRows<2>(3), phi_, net_ws_);
  const Eigen::Index M = S.cols();
  for (Eigen::Index m = 0; m < M; ++m) {
    const double th = S(2, m), v = S(3, m), om = S(4, m);
    const double u0 = U(0, m), u1 = U(1, m);
    dS(0, m) = v * std::cos(th);
    dS(1, m) = v * std::sin(th);
    dS(2, m) = om;
    dS(3, m) = (u0 - v) / p.tau_v + (phi_(0, m) * u0 + phi_(1, m) * u1) + W(0, m);
    dS(4, m) = (u1 - om) / p.tau_omega + (phi_(2, m) * u0 + phi_(3, m) * u1) + W(1, m);
  }
}

void EdgeEvaluator::track(const Trajectory& ref, const Control& u, EnsembleResult& out, bool keep_states) {
  const Eigen::Index M = problem_.disturbances.cols();
  const int n = static_cast<int>(ref.rows()) - 1;
  const auto& p = problem_.model.params();
  const double h = p.dt;
  out.violation.setZero(M);
  for (Eigen::Index m = 0; m < M; ++m) S_.col(m) = ref.row(0).transpose();
  if (keep_states) {
    out.tracked.resize(M * (n + 1), 5);
    for (Eigen::Index m = 0; m < M; ++m) out.tracked.row(m * (n + 1)) = ref.row(0);
  }
  for (int i = 0; i < n; ++i) {
    for (Eigen::Index m = 0; m < M; ++m) {
      const Eigen::Vector2d c = kanayamaCommand(gains_, S_(0, m), S_(1, m), S_(2, m), ref(i, 0), ref(i, 1), ref(i, 2),
                                                u[0], u[1]);
      U_(0, m) = std::clamp(c[0], p.v_cmd_min, p.v_cmd_max);
      U_(1, m) = std::clamp(c[1], p.omega_cmd_min, p.omega_cmd_max);
    }
    derivative(S_, U_, K1_);
    T_ = S_ + (0.5 * h) * K1_;
    derivative(T_, U_, K2_);
    T_ = S_ + (0.5 * h) * K2_;
    derivative(T_, U_, K3_);
    T_ = S_ + h * K3_;
    derivative(T_, U_, K4_);
    S_ += (h / 6.0) * (K1_ + 2.0 * K2_ + 2.0 * K3_ + K4_);
    for (Eigen::Index m = 0; m < M; ++m) {
      const double f = problem_.field->riskSdfWithKappa(S_.col(m).head<2>(), kappa_);
      if (f < 0.0) out.violation[m] += -f * h;
      if (keep_states) out.tracked.row(m * (n + 1) + i + 1) = S_.col(m).transpose();
    }
  }
  scratch_ = out.violation;
  out.cvar = risk::empiricalCvar(Eigen::Ref<Eigen::VectorXd>(scratch_), alpha_);
}

}  // namespace riskplan::planning
