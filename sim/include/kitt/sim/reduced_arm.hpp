#pragma once
/// @file
/// The arm in joint coordinates: kitt's own rigid-body dynamics (core/dynamics.hpp: recursive
/// Newton-Euler for C(q, qd) qd + g(q), the joint-space mass matrix M(q)) with the motor rows and
/// joint stops of ArmActuation solved exactly as a small boxed complementarity problem. The
/// default engine of the simulator; OdeArm is the reference it is measured against
/// (sim/README.md: static torques, energy of a free swing, tracking under a push, observer).
///
/// One step of length h (semi-implicit Euler, as ODE's dWorldStep):
///   M(q) (qd+ - qd) = h (tau_added + tau_applied - C(q, qd) qd - g(q) + tau_c)
///   q+ = q + h qd+
/// with tau_c the torques of the constraint rows, per joint j:
///   - hard motor row (cfm 0): qd+_j = v_j while |tau_c,j| < F_j; at +F_j qd+_j <= v_j, at -F_j
///     qd+_j >= v_j;
///   - damper row (cfm c > 0): tau_c,j = clamp((v_j - qd+_j) / c, -F_j, F_j), implicit in qd+;
///   - stop (q_j at or past lower - stop_margin, or upper + stop_margin, revolute joints): an
///     inelastic row qd+_j >= erp (lower - stop_margin - q_j) / h with tau_c,j >= 0 (the upper
///     stop mirrored). A motor row on that joint that drives further into the stop yields to
///     the stop row (the stop carries the load); one that drives out of it stays.
/// Every row is solved exactly (no iteration tolerance): with no row at a bound (the position
/// servo tracking) tau_c = M (v - qd) / h - (tau_added + tau_applied - C qd - g), one inverse
/// dynamics; otherwise an active-set method over the rows' states, each iteration one Cholesky
/// solve of the joints whose velocity is unknown.

#include <vector>

#include "kitt/core/dynamics.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/sim/arm_world.hpp"

namespace kitt::sim {

class ReducedArm final : public ArmWorld {
 public:
  /// Build the arm at rest at @p q0 (rad, size n).
  /// @throws core::ConfigError for a body without positive mass or a positive definite
  ///   inertia, a q0 of the wrong size, outside the position limits or not finite. RT-safe: no.
  ReducedArm(const core::KinematicModel& model, const core::JointVector& q0,
             const ArmWorldParams& params = {});

  int numJoints() const override { return n_; }
  void step(const ArmActuation& act, double h) override;
  void addForce(int body, const core::Vector3& p_BP, const core::Vector3& f_W) override;
  const core::JointVector& angles() const override { return q_; }
  void rates(core::JointVector& qd) const override { qd = qd_; }
  void feedbackTorques(core::JointVector& tau) const override { tau = tau_c_; }
  core::Vector3 pointPosition(int body, const core::Vector3& p_BP) const override;
  core::Vector3 pointVelocity(int body, const core::Vector3& p_BP) const override;
  bool finite() const override { return q_.allFinite() && qd_.allFinite(); }

  /// Steps whose active-set solve did not settle within its iteration bound (its last iterate
  /// is used: bounded torques, the velocity rows possibly violated). Expected 0.
  int unsettledSteps() const { return unsettled_; }
  /// Active-set iterations of the last step (0: the tracking fast path).
  int lastIterations() const { return last_iterations_; }

 private:
  enum class Row : unsigned char { kNone, kHard, kDamper };
  enum class State : unsigned char { kFree, kLow, kHigh };

  bool solveRows(double h);

  const core::KinematicModel& model_;
  ArmWorldParams params_;
  int n_ = 0;
  core::JointVector lower_stop_, upper_stop_;
  core::JointVector q_, qd_;
  core::JointVector tau_applied_;  // sum of J^T f of the forces added for the next step
  core::JointVector tau_c_;        // constraint torques of the last step
  core::DynamicsData dyn_;         // dynamics of q_ (kin valid for q_)
  mutable core::Jacobian3 Jv_;  // scratch of the point Jacobians (pointVelocity is const)
  // Step scratch.
  core::JointVector bias_, tau_free_, qdd_, target_, damping_, lo_, hi_, rhs_, v_;
  core::JointMatrix M_, K_;
  std::vector<Row> row_;
  std::vector<State> state_;
  std::vector<int> unknown_, known_;
  int unsettled_ = 0;
  int last_iterations_ = 0;
};

}  // namespace kitt::sim
