#include "kitt/sim/ode_arm.hpp"

#include <cmath>
#include <mutex>
#include <string>

#include <Eigen/Eigenvalues>

#include "kitt/core/check.hpp"

namespace kitt::sim {

namespace {

using core::idx;

std::once_flag ode_init_flag;

// ODE prints informational messages (e.g. "LCP internal error, s <= 0", harmless with
// dWorldStep) through its message handler; a simulator must not print from its step.
void silentMessage(int /*errnum*/, const char* /*msg*/, va_list /*ap*/) {}

void initOde() {
  std::call_once(ode_init_flag, [] {
    dInitODE2(0);
    dSetMessageHandler(&silentMessage);
  });
  // Every thread that calls ODE needs its per-thread data (odeinit.h); repeated calls are cheap.
  dAllocateODEDataForThread(static_cast<unsigned>(dAllocateMaskAll));
}

double wrapAngle(double a) { return std::remainder(a, 2.0 * M_PI); }

}  // namespace


OdeArm::OdeArm(const core::KinematicModel& model, const core::JointVector& q0,
               const OdeArmParams& params)
    : n_(model.numJoints()), world_cfm_(params.cfm) {
  validateArm(model, q0);
  initOde();
  world_ = dWorldCreate();
  dWorldSetGravity(world_, params.gravity_W.x(), params.gravity_W.y(), params.gravity_W.z());
  dWorldSetERP(world_, params.erp);
  dWorldSetCFM(world_, params.cfm);

  // Build at q = 0, where the hinge zero is the URDF zero, then move the bodies to q0: joints
  // keep their anchors, axes and reference rotation in body coordinates, so the hinge angles
  // then read q0 (dJointSetHingeAxisOffset gets this wrong for rotated joint frames).
  core::KinematicData kin(model);
  core::forwardKinematics(model, kin, core::JointVector::Zero(n_));

  bodies_.reserve(idx(n_));
  com_B_.reserve(idx(n_));
  for (int b = 1; b < model.numBodies(); ++b) {
    const core::BodyInertial& in = model.bodyInertial(b);
    // The ODE body frame is the body frame translated to the centre of mass (ODE requires the
    // COM at the body origin), so the inertia about the COM in body axes goes in unchanged.
    dBodyID body = dBodyCreate(world_);
    dMass mass;
    const core::Matrix3& I = in.I_Bcom_B;
    dMassSetParameters(&mass, in.mass, 0, 0, 0, I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2),
                       I(1, 2));
    dBodySetMass(body, &mass);
    bodies_.push_back(body);
    com_B_.push_back(in.com_B);
  }
  placeBodies(kin);

  joints_.reserve(idx(n_));
  feedback_.resize(idx(n_));  // fixed from here on: ODE keeps pointers into it
  for (int j = 0; j < n_; ++j) {
    dJointID h = dJointCreateHinge(world_, nullptr);
    dBodyID child = bodies_[idx(j)];
    dBodyID parent = j == 0 ? nullptr : bodies_[idx(j - 1)];
    // (child, parent): angle, rate and torque are the child's about +axis (URDF sign).
    dJointAttach(h, child, parent);
    const core::Vector3& p = kin.p_WJ[idx(j)];
    const core::Vector3& a = kin.axis_W[idx(j)];
    dJointSetHingeAnchor(h, p.x(), p.y(), p.z());
    dJointSetHingeAxis(h, a.x(), a.y(), a.z());
    if (model.jointType(j) == core::JointType::kRevolute) {
      const core::JointLimits& l = model.jointLimits(j);
      dJointSetHingeParam(h, dParamLoStop, l.lower - params.stop_margin);
      dJointSetHingeParam(h, dParamHiStop, l.upper + params.stop_margin);
    }
    dJointSetHingeParam(h, dParamFMax, 0.0);
    dJointSetFeedback(h, &feedback_[idx(j)]);
    joints_.push_back(h);
  }
  core::forwardKinematics(model, kin, q0);
  placeBodies(kin);
  q_ = q0;
  updateAngles();
}

void OdeArm::placeBodies(const core::KinematicData& kin) {
  for (int b = 1; b <= n_; ++b) {
    const core::Isometry3& X_WB = kin.X_WB[idx(b)];
    const core::Vector3 c_W = X_WB * com_B_[idx(b - 1)];
    dBodyID body = bodies_[idx(b - 1)];
    dBodySetPosition(body, c_W.x(), c_W.y(), c_W.z());
    dMatrix3 R;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R[r * 4 + c] = X_WB.linear()(r, c);
      R[r * 4 + 3] = 0.0;
    }
    dBodySetRotation(body, R);
    dBodySetLinearVel(body, 0, 0, 0);
    dBodySetAngularVel(body, 0, 0, 0);
  }
}

OdeArm::~OdeArm() {
  if (world_ != nullptr) dWorldDestroy(world_);
}

void OdeArm::step(const ArmActuation& act, double h) {
  KITT_DEMAND(act.motor_velocity.size() == n_ && act.motor_max_torque.size() == n_ &&
              act.motor_cfm.size() == n_ && act.added_torque.size() == n_);
  for (int j = 0; j < n_; ++j) {
    dJointID jt = joints_[idx(j)];
    dJointSetHingeParam(jt, dParamVel, act.motor_velocity(j));
    dJointSetHingeParam(jt, dParamFMax, act.motor_max_torque(j));
    dJointSetHingeParam(jt, dParamCFM, act.motor_cfm(j) > 0.0 ? act.motor_cfm(j) : world_cfm_);
    if (act.added_torque(j) != 0.0) dJointAddHingeTorque(jt, act.added_torque(j));
  }
  dWorldStep(world_, h);
  updateAngles();
}

void OdeArm::addForce(int body, const core::Vector3& p_BP, const core::Vector3& f_W) {
  KITT_DEMAND(body >= 1 && body <= n_);
  const core::Vector3 p_W = pointPosition(body, p_BP);
  dBodyAddForceAtPos(bodies_[idx(body - 1)], f_W.x(), f_W.y(), f_W.z(), p_W.x(), p_W.y(),
                     p_W.z());
}

void OdeArm::updateAngles() {
  for (int j = 0; j < n_; ++j) {
    const double a = dJointGetHingeAngle(joints_[idx(j)]);
    // ODE returns the angle in (-pi, pi]; follow it from the previous value.
    q_(j) += wrapAngle(a - q_(j));
  }
}

void OdeArm::rates(core::JointVector& qd) const {
  qd.resize(n_);
  for (int j = 0; j < n_; ++j) qd(j) = dJointGetHingeAngleRate(joints_[idx(j)]);
}

void OdeArm::feedbackTorques(core::JointVector& tau) const {
  tau.resize(n_);
  for (int j = 0; j < n_; ++j) {
    dJointID jt = joints_[idx(j)];
    const dJointFeedback& fb = feedback_[idx(j)];
    dVector3 axis;
    dVector3 anchor;
    dJointGetHingeAxis(jt, axis);
    dJointGetHingeAnchor(jt, anchor);
    const dReal* c1 = dBodyGetPosition(bodies_[idx(j)]);
    const core::Vector3 f1(fb.f1[0], fb.f1[1], fb.f1[2]);
    const core::Vector3 t1(fb.t1[0], fb.t1[1], fb.t1[2]);
    const core::Vector3 r(c1[0] - anchor[0], c1[1] - anchor[1], c1[2] - anchor[2]);
    const core::Vector3 m = t1 + r.cross(f1);
    tau(j) = axis[0] * m.x() + axis[1] * m.y() + axis[2] * m.z();
  }
}

core::Vector3 OdeArm::pointPosition(int body, const core::Vector3& p_BP) const {
  KITT_DEMAND(body >= 1 && body <= n_);
  const core::Vector3 rel = p_BP - com_B_[idx(body - 1)];
  dVector3 out;
  dBodyGetRelPointPos(bodies_[idx(body - 1)], rel.x(), rel.y(), rel.z(), out);
  return {out[0], out[1], out[2]};
}

core::Vector3 OdeArm::pointVelocity(int body, const core::Vector3& p_BP) const {
  KITT_DEMAND(body >= 1 && body <= n_);
  const core::Vector3 rel = p_BP - com_B_[idx(body - 1)];
  dVector3 out;
  dBodyGetRelPointVel(bodies_[idx(body - 1)], rel.x(), rel.y(), rel.z(), out);
  return {out[0], out[1], out[2]};
}

bool OdeArm::finite() const {
  for (dBodyID b : bodies_) {
    const dReal* p = dBodyGetPosition(b);
    const dReal* q = dBodyGetQuaternion(b);
    const dReal* v = dBodyGetLinearVel(b);
    const dReal* w = dBodyGetAngularVel(b);
    for (int i = 0; i < 3; ++i) {
      if (!std::isfinite(p[i]) || !std::isfinite(v[i]) || !std::isfinite(w[i])) return false;
    }
    for (int i = 0; i < 4; ++i) {
      if (!std::isfinite(q[i])) return false;
    }
  }
  return true;
}

}  // namespace kitt::sim
