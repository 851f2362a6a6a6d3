#include "kitt/sim/reduced_arm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "kitt/core/check.hpp"

namespace kitt::sim {

namespace {

using core::idx;
using core::JointVector;
using core::Vector3;

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

ReducedArm::ReducedArm(const core::KinematicModel& model, const JointVector& q0,
                       const ArmWorldParams& params)
    : model_(model), params_(params), n_(model.numJoints()), dyn_(model) {
  validateArm(model, q0);
  lower_stop_.resize(n_);
  upper_stop_.resize(n_);
  for (int j = 0; j < n_; ++j) {
    const core::JointLimits& l = model.jointLimits(j);
    const bool revolute = model.jointType(j) == core::JointType::kRevolute;
    lower_stop_(j) = revolute ? l.lower - params.stop_margin : -kInf;
    upper_stop_(j) = revolute ? l.upper + params.stop_margin : kInf;
  }
  q_ = q0;
  qd_.setZero(n_);
  tau_applied_.setZero(n_);
  tau_c_.setZero(n_);
  Jv_.setZero(3, n_);
  for (JointVector* v : {&bias_, &tau_free_, &qdd_, &target_, &damping_, &lo_, &hi_, &rhs_, &v_}) {
    v->setZero(n_);
  }
  M_.setZero(n_, n_);
  K_.setZero(n_, n_);
  row_.assign(idx(n_), Row::kNone);
  state_.assign(idx(n_), State::kFree);
  unknown_.assign(idx(n_), 0);
  known_.assign(idx(n_), 0);
  core::updateDynamics(model_, dyn_, q_);
  // The static torques at the start: what the rows carry when the arm is held at rest.
  core::gravityTorques(model_, dyn_, params_.gravity_W, tau_c_);
}

void ReducedArm::addForce(int body, const Vector3& p_BP, const Vector3& f_W) {
  KITT_DEMAND(body >= 1 && body <= n_);
  core::pointPositionJacobian(model_, dyn_.kin, body, p_BP, Jv_);
  tau_applied_.noalias() += Jv_.transpose() * f_W;
}

Vector3 ReducedArm::pointPosition(int body, const Vector3& p_BP) const {
  KITT_DEMAND(body >= 1 && body <= n_);
  return dyn_.kin.X_WB[idx(body)] * p_BP;
}

Vector3 ReducedArm::pointVelocity(int body, const Vector3& p_BP) const {
  KITT_DEMAND(body >= 1 && body <= n_);
  core::pointPositionJacobian(model_, dyn_.kin, body, p_BP, Jv_);
  return Jv_ * qd_;
}

void ReducedArm::step(const ArmActuation& act, double h) {
  KITT_DEMAND(act.motor_velocity.size() == n_ && act.motor_max_torque.size() == n_ &&
              act.motor_cfm.size() == n_ && act.added_torque.size() == n_ && h > 0.0);
  bool all_hard = true;
  for (int j = 0; j < n_; ++j) {
    const auto u = idx(j);
    Row row = Row::kNone;
    double target = 0.0;
    double damping = 0.0;
    double lo = -kInf;
    double hi = kInf;
    const double fmax = act.motor_max_torque(j);
    if (fmax > 0.0) {
      target = act.motor_velocity(j);
      lo = -fmax;
      hi = fmax;
      if (act.motor_cfm(j) > 0.0) {
        row = Row::kDamper;
        damping = 1.0 / act.motor_cfm(j);
      } else {
        row = Row::kHard;
      }
    }
    // A stop is an inelastic one-sided row; it takes the joint over from a motor row that drives
    // further into it (for a damper row: whose force would push in).
    if (q_(j) <= lower_stop_(j)) {
      const double s = params_.erp * (lower_stop_(j) - q_(j)) / h;
      if (row == Row::kNone || target < s) {
        row = Row::kHard;
        target = s;
        damping = 0.0;
        lo = 0.0;
        hi = kInf;
      }
    } else if (q_(j) >= upper_stop_(j)) {
      const double s = params_.erp * (upper_stop_(j) - q_(j)) / h;
      if (row == Row::kNone || target > s) {
        row = Row::kHard;
        target = s;
        damping = 0.0;
        lo = -kInf;
        hi = 0.0;
      }
    }
    row_[u] = row;
    state_[u] = State::kFree;
    target_(j) = target;
    damping_(j) = damping;
    lo_(j) = lo;
    hi_(j) = hi;
    all_hard = all_hard && row == Row::kHard;
  }

  last_iterations_ = 0;
  bool settled = true;
  bool done = false;
  if (all_hard) {
    // Every joint's new rate is prescribed (the position servo): the row torques are the inverse
    // dynamics of qdd = (v - qd) / h, valid when none exceeds its bound.
    qdd_ = (target_ - qd_) / h;
    core::inverseDynamics(model_, dyn_, qd_, qdd_, params_.gravity_W, tau_c_);
    tau_c_ -= act.added_torque + tau_applied_;
    done = true;
    for (int j = 0; j < n_ && done; ++j) done = tau_c_(j) >= lo_(j) && tau_c_(j) <= hi_(j);
    if (done) v_ = target_;
  }
  if (!done) {
    // C(q, qd) qd + g(q) by one Newton-Euler pass with zero acceleration (only here: the
    // tracking fast path above needs none).
    qdd_.setZero(n_);
    core::inverseDynamics(model_, dyn_, qd_, qdd_, params_.gravity_W, bias_);
    tau_free_ = act.added_torque + tau_applied_ - bias_;
    settled = solveRows(h);
  }
  if (!settled) ++unsettled_;

  qd_ = v_;
  q_ += h * qd_;
  tau_applied_.setZero(n_);
  core::updateDynamics(model_, dyn_, q_);
}

bool ReducedArm::solveRows(double h) {
  // M (v - qd) = h (tau_free + tau_c): rhs_ = M qd + h tau_free, so M v = rhs_ + h tau_c.
  core::massMatrix(model_, dyn_, M_);
  rhs_.noalias() = M_ * qd_;
  rhs_ += h * tau_free_;
  // Each row is free (hard: v_j = target; damper: tau_j = d (target - v_j)) or at one of its
  // torque bounds. Block pivoting moves every inconsistent row at once; after n iterations only
  // the lowest-index one (Murty's rule, finite for the positive definite M).
  const int max_iterations = 4 * n_ + 4;
  for (int it = 0; it < max_iterations; ++it) {
    last_iterations_ = it + 1;
    int nu = 0;
    int nk = 0;
    K_ = M_;
    JointVector& r = qdd_;  // scratch: the right-hand side of this iteration
    r = rhs_;
    for (int j = 0; j < n_; ++j) {
      const auto u = idx(j);
      if (row_[u] == Row::kNone) {
        unknown_[idx(nu++)] = j;
        continue;
      }
      if (state_[u] == State::kLow) {
        r(j) += h * lo_(j);
        unknown_[idx(nu++)] = j;
      } else if (state_[u] == State::kHigh) {
        r(j) += h * hi_(j);
        unknown_[idx(nu++)] = j;
      } else if (row_[u] == Row::kDamper) {
        K_(j, j) += h * damping_(j);
        r(j) += h * damping_(j) * target_(j);
        unknown_[idx(nu++)] = j;
      } else {
        known_[idx(nk++)] = j;
        v_(j) = target_(j);
      }
    }
    if (nu > 0) {
      core::JointMatrix A(nu, nu);
      JointVector y(nu);
      for (int a = 0; a < nu; ++a) {
        const int ja = unknown_[idx(a)];
        double ya = r(ja);
        for (int k = 0; k < nk; ++k) ya -= K_(ja, known_[idx(k)]) * v_(known_[idx(k)]);
        y(a) = ya;
        for (int c = 0; c < nu; ++c) A(a, c) = K_(ja, unknown_[idx(c)]);
      }
      const Eigen::LLT<core::JointMatrix> llt(A);
      y = llt.solve(y);
      for (int a = 0; a < nu; ++a) v_(unknown_[idx(a)]) = y(a);
    }
    // The row torques of this iterate: M v = rhs_ + h tau_c.
    tau_c_.noalias() = M_ * v_;
    tau_c_ = (tau_c_ - rhs_) / h;
    int first_violation = -1;
    bool changed = false;
    for (int j = 0; j < n_; ++j) {
      const auto u = idx(j);
      if (row_[u] == Row::kNone) {
        tau_c_(j) = 0.0;
        continue;
      }
      const double tol_tau = 1e-9 * std::max(1.0, std::abs(tau_c_(j)));
      const double tol_v = 1e-12 * std::max(1.0, std::abs(target_(j)));
      State next = state_[u];
      if (state_[u] == State::kFree) {
        if (tau_c_(j) > hi_(j) + tol_tau) next = State::kHigh;
        if (tau_c_(j) < lo_(j) - tol_tau) next = State::kLow;
      } else {
        // At a bound the row's rate must be on the side that makes it push there: below the
        // target at the upper bound (hard row), or where d (target - v) exceeds it (damper).
        const double bound = state_[u] == State::kHigh ? hi_(j) : lo_(j);
        const double v_edge =
            row_[u] == Row::kHard ? target_(j) : target_(j) - bound / damping_(j);
        if (state_[u] == State::kHigh && v_(j) > v_edge + tol_v) next = State::kFree;
        if (state_[u] == State::kLow && v_(j) < v_edge - tol_v) next = State::kFree;
      }
      if (next == state_[u]) continue;
      if (first_violation < 0) first_violation = j;
      if (it < n_) {
        state_[u] = next;
        changed = true;
      }
    }
    if (first_violation < 0) return true;
    if (!changed) {
      const auto u = idx(first_violation);
      const int j = first_violation;
      if (state_[u] != State::kFree) {
        state_[u] = State::kFree;
      } else {
        state_[u] = tau_c_(j) > hi_(j) ? State::kHigh : State::kLow;
      }
    }
  }
  // Not settled: keep the torques within their bounds and take the rates that follow from them.
  for (int j = 0; j < n_; ++j) tau_c_(j) = std::clamp(tau_c_(j), lo_(j), hi_(j));
  const Eigen::LLT<core::JointMatrix> llt(M_);
  v_ = llt.solve(rhs_ + h * tau_c_);
  return false;
}

}  // namespace kitt::sim
