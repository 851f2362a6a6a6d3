#include "kitt/core/dynamics.hpp"

#include "kitt/core/check.hpp"

namespace kitt::core {

namespace {

// Velocities of the chain for qd: angular velocity of every body, linear velocity of every
// body's centre of mass (world frame). Body b = j + 1 is moved by joint j.
void forwardVelocities(const KinematicModel& model, DynamicsData& d,
                       const Eigen::Ref<const Eigen::VectorXd>& qd) {
  const int n = model.numJoints();
  d.omega[0].setZero();
  Vector3 v_joint = Vector3::Zero();  // velocity of the current joint origin
  for (int j = 0; j < n; ++j) {
    const size_t b = idx(j + 1);
    const size_t p = idx(j);
    if (j > 0) v_joint += d.omega[p].cross(d.kin.p_WJ[p] - d.kin.p_WJ[p - 1]);
    d.omega[b] = d.omega[p] + d.kin.axis_W[p] * qd(j);
    d.acc_joint[b] = v_joint;  // reused: velocity of joint j's origin
    d.vel_com[b] = v_joint + d.omega[b].cross(d.com_W[b] - d.kin.p_WJ[p]);
  }
}

}  // namespace

DynamicsData::DynamicsData(const KinematicModel& model)
    : kin(model),
      com_W(idx(model.numBodies()), Vector3::Zero()),
      I_W(idx(model.numBodies()), Matrix3::Zero()),
      omega(idx(model.numBodies()), Vector3::Zero()),
      omega_dot(idx(model.numBodies()), Vector3::Zero()),
      acc_joint(idx(model.numBodies()), Vector3::Zero()),
      vel_com(idx(model.numBodies()), Vector3::Zero()),
      force(idx(model.numBodies() + 1), Vector3::Zero()),
      moment(idx(model.numBodies() + 1), Vector3::Zero()),
      Jv(3, model.numJoints()) {}

void updateDynamics(const KinematicModel& model, DynamicsData& data,
                    const Eigen::Ref<const Eigen::VectorXd>& q) {
  forwardKinematics(model, data.kin, q);
  for (int b = 0; b < model.numBodies(); ++b) {
    const BodyInertial& in = model.bodyInertial(b);
    const Isometry3& X_WB = data.kin.X_WB[idx(b)];
    data.com_W[idx(b)] = X_WB * in.com_B;
    data.I_W[idx(b)] = X_WB.linear() * in.I_Bcom_B * X_WB.linear().transpose();
  }
  data.valid = true;
}

void inverseDynamics(const KinematicModel& model, DynamicsData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& qd,
                     const Eigen::Ref<const Eigen::VectorXd>& qdd, const Vector3& gravity_W,
                     JointVector& tau) {
  KITT_DEMAND(data.valid);
  const int n = model.numJoints();
  KITT_DEMAND(qd.size() == n && qdd.size() == n);
  DynamicsData& d = data;
  // Forward pass (world frame). Gravity enters as an upward acceleration of the fixed base
  // (Luh, Walker, Paul 1980), so no body needs an explicit weight.
  d.omega[0].setZero();
  d.omega_dot[0].setZero();
  Vector3 a_joint = -gravity_W;  // linear acceleration of the current joint origin
  for (int j = 0; j < n; ++j) {
    const size_t b = idx(j + 1);
    const size_t p = idx(j);
    if (j > 0) {
      const Vector3 r = d.kin.p_WJ[p] - d.kin.p_WJ[p - 1];
      a_joint += d.omega_dot[p].cross(r) + d.omega[p].cross(d.omega[p].cross(r));
    }
    const Vector3& z = d.kin.axis_W[p];
    d.omega[b] = d.omega[p] + z * qd(j);
    d.omega_dot[b] = d.omega_dot[p] + z * qdd(j) + d.omega[p].cross(z * qd(j));
    d.acc_joint[b] = a_joint;
  }
  // Backward pass: force and moment (about joint j's origin) that body j applies to body j+1.
  Vector3 f_child = Vector3::Zero();
  Vector3 n_child = Vector3::Zero();
  for (int j = n - 1; j >= 0; --j) {
    const size_t b = idx(j + 1);
    const size_t p = idx(j);
    const Vector3 r_c = d.com_W[b] - d.kin.p_WJ[p];
    const Vector3 a_c =
        d.acc_joint[b] + d.omega_dot[b].cross(r_c) + d.omega[b].cross(d.omega[b].cross(r_c));
    const double m = model.bodyInertial(j + 1).mass;
    const Vector3 F = m * a_c;
    const Vector3 N = d.I_W[b] * d.omega_dot[b] + d.omega[b].cross(d.I_W[b] * d.omega[b]);
    Vector3 moment = N + r_c.cross(F) + n_child;
    if (j + 1 < n) moment += (d.kin.p_WJ[p + 1] - d.kin.p_WJ[p]).cross(f_child);
    f_child = F + f_child;
    n_child = moment;
    tau(j) = d.kin.axis_W[p].dot(moment);
  }
}

void gravityTorques(const KinematicModel& model, DynamicsData& data, const Vector3& gravity_W,
                    JointVector& g) {
  const int n = model.numJoints();
  g.resize(n);
  const JointVector zero = JointVector::Zero(n);
  inverseDynamics(model, data, zero, zero, gravity_W, g);
}

void coriolisTorques(const KinematicModel& model, DynamicsData& data,
                     const Eigen::Ref<const Eigen::VectorXd>& qd, JointVector& c) {
  const int n = model.numJoints();
  c.resize(n);
  const JointVector zero = JointVector::Zero(n);
  inverseDynamics(model, data, qd, zero, Vector3::Zero(), c);
}

void coriolisTransposeTorques(const KinematicModel& model, DynamicsData& data,
                              const Eigen::Ref<const Eigen::VectorXd>& qd, JointVector& ct) {
  KITT_DEMAND(data.valid);
  const int n = model.numJoints();
  KITT_DEMAND(qd.size() == n);
  ct.resize(n);
  DynamicsData& d = data;
  forwardVelocities(model, d, qd);
  // dT/dq_i: turning joint i by delta rotates the subtree beyond it rigidly, which leaves the
  // subtree's own relative motion unchanged and only turns the parent body's twist V_a seen by
  // the subtree. With the spatial momentum H of the subtree (about joint i's origin p_i),
  // dT/dq_i = (V_a x S_i) . H, S_i = (z_i; 0) at p_i, and V_a = (w_a; v_a(p_i)), so
  //   dT/dq_i = (w_a x z_i) . L_pi + (v_a(p_i) x z_i) . P.
  Vector3 P = Vector3::Zero();  // linear momentum of the subtree beyond the current joint
  Vector3 L = Vector3::Zero();  // its angular momentum about the current joint's origin
  for (int j = n - 1; j >= 0; --j) {
    const size_t b = idx(j + 1);
    const size_t p = idx(j);
    const double m = model.bodyInertial(j + 1).mass;
    if (j + 1 < n) L += (d.kin.p_WJ[p + 1] - d.kin.p_WJ[p]).cross(P);
    const Vector3 mv = m * d.vel_com[b];
    L += d.I_W[b] * d.omega[b] + (d.com_W[b] - d.kin.p_WJ[p]).cross(mv);
    P += mv;
    const Vector3& z = d.kin.axis_W[p];
    const Vector3& w_a = d.omega[p];
    const Vector3& v_a = d.acc_joint[b];  // velocity of joint j's origin (forwardVelocities)
    ct(j) = w_a.cross(z).dot(L) + v_a.cross(z).dot(P);
  }
}

void massMatrix(const KinematicModel& model, DynamicsData& data, JointMatrix& M) {
  KITT_DEMAND(data.valid);
  const int n = model.numJoints();
  M.setZero(n, n);
  // M = sum_b m_b Jv_b^T Jv_b + Jw_b^T I_b Jw_b, Jacobians at each body's centre of mass; the
  // angular Jacobian of body b has the joint axes z_j (j < b) as columns.
  for (int b = 1; b < model.numBodies(); ++b) {
    const BodyInertial& in = model.bodyInertial(b);
    pointPositionJacobian(model, data.kin, b, in.com_B, data.Jv);
    M.noalias() += in.mass * (data.Jv.transpose() * data.Jv);
    const Matrix3& I = data.I_W[idx(b)];
    for (int i = 0; i < b; ++i) {
      const Vector3 Iz = I * data.kin.axis_W[idx(i)];
      for (int k = 0; k < b; ++k) M(k, i) += data.kin.axis_W[idx(k)].dot(Iz);
    }
  }
}

void momentumObserverStep(const KinematicModel& model, DynamicsData& data,
                          const MomentumObserverParams& params, MomentumObserverState& state,
                          const Eigen::Ref<const Eigen::VectorXd>& q,
                          const Eigen::Ref<const Eigen::VectorXd>& qd,
                          const Eigen::Ref<const Eigen::VectorXd>& tau, double dt) {
  const int n = model.numJoints();
  KITT_DEMAND(q.size() == n && qd.size() == n && tau.size() == n && dt > 0.0);
  updateDynamics(model, data, q);
  JointMatrix M;
  massMatrix(model, data, M);
  const JointVector p = M * qd;
  if (!state.initialized) {
    state.p0 = p;
    state.integral.setZero(n);
    state.residual.setZero(n);
    state.beta.setZero(n);
    state.initialized = true;
  } else {
    // Explicit Euler on the integral with the previous sample's beta and residual
    // (De Luca & Mattone 2003, eq. of the residual r).
    state.integral += dt * (tau + state.beta + state.residual);
    state.residual = params.gain * (p - state.p0 - state.integral);
  }
  JointVector ct;
  JointVector g;
  coriolisTransposeTorques(model, data, qd, ct);
  gravityTorques(model, data, params.gravity_W, g);
  state.beta = ct - g;
}

}  // namespace kitt::core
