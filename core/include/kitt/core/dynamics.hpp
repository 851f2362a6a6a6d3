#pragma once
/// @file
/// Rigid-body dynamics of a serial chain (Model/Data split over KinematicModel):
///
///   M(q) qdd + C(q, qd) qd + g(q) = tau + tau_ext
///
/// with tau the joint (actuator / link-side sensor) torque and tau_ext = sum_c J_c^T f_c the
/// torque of external forces f_c acting at points c. All quantities in SI units, joint order base
/// to tip, world frame W = robot base frame. Inertias are the lumped body inertials of the
/// KinematicModel (links folded by fixed joints included).
///
/// Also the generalized-momentum observer (De Luca & Mattone, ICRA 2003; Haddadin, De Luca,
/// Albu-Schaeffer, T-RO 2017, Sec. IV): with p = M qd and Mdot = C + C^T,
///   pdot = tau + C^T qd - g + tau_ext,
///   r = K_O (p - p(0) - int (tau + C^T qd - g + r) dt)   =>   rdot = K_O (tau_ext - r),
/// i.e. r is tau_ext through a first-order low pass with time constant 1/K_O.

#include <vector>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"

namespace kitt::core {

/// Standard gravity in the world frame (z up), m/s^2.
inline const Vector3 kGravityW{0.0, 0.0, -9.81};

/// Buffers for the dynamics of one configuration. Construct once (allocates), then use without
/// allocation.
struct DynamicsData {
  explicit DynamicsData(const KinematicModel& model);

  /// Forward kinematics of the configuration (filled by updateDynamics).
  KinematicData kin;
  /// True once updateDynamics filled the buffers for kin.q.
  bool valid = false;
  /// Centre of mass (m) and rotational inertia about it (kg m^2) of every body, world frame,
  /// size n + 1 (body 0 = base, unused by the algorithms).
  std::vector<Vector3> com_W;
  std::vector<Matrix3> I_W;

  // Scratch of the recursive algorithms (per body).
  std::vector<Vector3> omega;
  std::vector<Vector3> omega_dot;
  std::vector<Vector3> acc_joint;
  std::vector<Vector3> vel_com;
  std::vector<Vector3> force;
  std::vector<Vector3> moment;
  Jacobian3 Jv;
};

/// Forward kinematics plus world-frame centres of mass and inertias for @p q (rad, size n).
/// @pre q.size() == model.numJoints(). RT-safe: yes.
void updateDynamics(const KinematicModel& model, DynamicsData& data,
                    const Eigen::Ref<const Eigen::VectorXd>& q);

/// Recursive Newton-Euler inverse dynamics: tau = M qdd + C qd + g for the configuration of the
/// last updateDynamics, velocity @p qd (rad/s), acceleration @p qdd (rad/s^2) and gravity
/// @p gravity_W (m/s^2, world; zero to drop the gravity term). Output tau in Nm, size n.
/// @pre data.valid. RT-safe: yes.
void inverseDynamics(const KinematicModel& model, DynamicsData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& qd,
                     const Eigen::Ref<const Eigen::VectorXd>& qdd, const Vector3& gravity_W,
                     JointVector& tau);

/// Gravity torques g(q) (Nm): the joint torques that hold the chain at rest against
/// @p gravity_W. @pre data.valid. RT-safe: yes.
void gravityTorques(const KinematicModel& model, DynamicsData& data, const Vector3& gravity_W,
                    JointVector& g);

/// Coriolis and centrifugal torques C(q, qd) qd (Nm). @pre data.valid. RT-safe: yes.
void coriolisTorques(const KinematicModel& model, DynamicsData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& qd, JointVector& c);

/// C(q, qd)^T qd (Nm), the velocity term of the momentum equation. Independent of how C is
/// factored: (C^T qd)_i = 1/2 qd^T (dM/dq_i) qd = dT/dq_i at fixed qd (T = kinetic energy).
/// @pre data.valid. RT-safe: yes.
void coriolisTransposeTorques(const KinematicModel& model, DynamicsData& data,
                              const Eigen::Ref<const Eigen::VectorXd>& qd, JointVector& ct);

/// Joint-space mass matrix M(q) (kg m^2), n x n, symmetric positive definite.
/// @pre data.valid. RT-safe: yes.
void massMatrix(const KinematicModel& model, DynamicsData& data, JointMatrix& M);

/// Parameters of the momentum observer.
struct MomentumObserverParams {
  /// Observer gain K_O per joint, 1/s (the residual's bandwidth). Explicit Euler is stable for
  /// K_O * dt < 2.
  double gain = 100.0;
  /// Gravity used by the observer's model, world frame, m/s^2.
  Vector3 gravity_W = kGravityW;
};

/// State of the momentum observer (plain, copyable).
struct MomentumObserverState {
  bool initialized = false;
  JointVector p0;        ///< momentum at start, N m s
  JointVector integral;  ///< int (tau + C^T qd - g + r) dt, N m s
  JointVector beta;      ///< C^T qd - g at the previous sample, Nm
  JointVector residual;  ///< r, the estimate of tau_ext, Nm
};

/// One observer sample: @p q (rad), @p qd (rad/s) at the new sample and @p tau (Nm), the joint
/// torque that acted over the @p dt (s) since the previous sample. The first call initialises
/// (residual 0). Uses @p data as scratch (updateDynamics(q) is called inside).
/// Discretisation: I += dt (tau + beta_prev + r_prev); r = K_O (M(q) qd - p0 - I).
/// @pre sizes n; dt > 0. RT-safe: yes.
void momentumObserverStep(const KinematicModel& model, DynamicsData& data,
                          const MomentumObserverParams& params, MomentumObserverState& state,
                          const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Ref<const Eigen::VectorXd>& qd,
                          const Eigen::Ref<const Eigen::VectorXd>& tau, double dt);

}  // namespace kitt::core
