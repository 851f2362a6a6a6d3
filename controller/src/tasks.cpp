#include "kitt/controller/tasks.hpp"

#include <algorithm>
#include <cmath>

namespace kitt::controller {

TaskState::TaskState(const core::KinematicModel& model, const ControllerParams& params)
    : data_cmd(model),
      data_msr(model),
      estimator(model),
      ttc(kNumStacks, params.ttc, kStackEe),
      solver{StackSolver(model.numJoints(), params.ik_eps),
             StackSolver(model.numJoints(), params.ik_eps),
             StackSolver(model.numJoints(), params.ik_eps)} {
  const int n = model.numJoints();
  tip_body = model.link(model.tipLink()).body;
  p_BT = model.link(model.tipLink()).X_BL.translation();
  ic_body = tip_body;
  ic_p_BC = p_BT;
  J6.setZero(6, n);
  J3.setZero(3, n);
  J_ee.setZero(6, n);
  J_ic.setZero(3, n);
  J_ns.setZero(3, n);
  J_ori.setZero(3, n);
  x_ee.setZero(6);
  x_ic.setZero(3);
  x_ns.setZero(3);
  x_ori.setZero(3);
  qdot.setZero(n);
  qdot_prev.setZero(n);
  tare.sum.setZero(n);
  tare.sum_sq.setZero(n);
  tare.bias.setZero(n);
  tare.sigma.setZero(n);
  tau_ext.setZero(n);
  force = params.force;
  vel_limit = model.velocityLimits() * params.velocity_scale;
  lower = model.lowerLimits().array() + params.position_margin;
  upper = model.upperLimits().array() - params.position_margin;
}

core::Vector3 rotationError(const core::Matrix3& R_d, const core::Matrix3& R) {
  const Eigen::AngleAxisd aa(R_d * R.transpose());
  return aa.angle() * aa.axis();
}

void updateKinematics(const core::KinematicModel& model, const ControllerParams& params,
                      const core::JointVector& q_cmd, const core::RobotStatus& status,
                      TaskState& ts) {
  core::forwardKinematics(model, ts.data_cmd, q_cmd);
  core::forwardKinematics(model, ts.data_msr, status.q);
  ts.tau_ext = status.tau_ext - ts.tare.bias;
  ts.force.eps = params.force.eps;
  ts.force.same_point_tolerance = params.force.same_point_tolerance;
  ts.force.residual_margin = params.force.residual_margin;
  ts.force.torque_threshold = params.force.torque_threshold.cwiseMax(params.tare_sigmas *
                                                                     ts.tare.sigma);
  if (ts.tare.active) {
    // The arm is held still while the tare measures: nothing it sees is a contact.
    ts.contact = ContactEstimate{};
  } else {
    ts.estimator.estimate(model, ts.data_msr, ts.tau_ext, ts.force, ts.contact);
  }
  ts.force_norm = ts.contact.in_contact ? ts.contact.f_W.norm() : 0.0;
}

void startTare(TaskState& ts) {
  Tare& t = ts.tare;
  t.active = true;
  t.window = 0.0;
  t.waited = 0.0;
  t.samples = 0;
  t.sum.setZero();
  t.sum_sq.setZero();
}

bool tareStep(const ControllerParams& params, const core::RobotStatus& status, double dt,
              TaskState& ts) {
  Tare& t = ts.tare;
  if (!t.active) return false;
  t.waited += dt;
  if (status.qd.cwiseAbs().maxCoeff() > params.tare_rest_speed ||
      status.tau_ext.cwiseAbs().maxCoeff() > params.tare_max_bias) {
    // Moving (still settling, or pushed): the arm's dynamics would enter the mean. A torque
    // beyond any plausible bias is a hand on the arm, which the tare must not absorb.
    t.window = 0.0;
    t.samples = 0;
    t.sum.setZero();
    t.sum_sq.setZero();
  } else {
    t.sum += status.tau_ext;
    t.sum_sq += status.tau_ext.cwiseAbs2();
    ++t.samples;
    t.window += dt;
  }
  if (t.window >= params.tare_time && t.samples >= 2) {
    const double k = static_cast<double>(t.samples);
    t.bias = t.sum / k;
    // Sample variance (k - 1); the difference of sums cannot go below 0 but for rounding.
    t.sigma = ((t.sum_sq - k * t.bias.cwiseAbs2()) / (k - 1.0)).cwiseMax(0.0).cwiseSqrt();
    t.active = false;
    ++t.count;
  } else if (t.waited >= params.tare_max_wait) {
    t.active = false;
    ++t.failures;
  }
  return t.active;
}

void updateDesiredStack(const ControllerParams& params, double f, TaskState& ts) {
  // Table I with a hysteresis band below each threshold.
  const double h = params.hysteresis;
  const int up = f >= params.fs ? kStackIcEe : (f >= params.fi ? kStackEeIc : kStackEe);
  const int down =
      f >= params.fs - h ? kStackIcEe : (f >= params.fi - h ? kStackEeIc : kStackEe);
  if (up > ts.desired) {
    ts.desired = up;
  } else if (down < ts.desired) {
    ts.desired = down;
  }
}

void computeEeTask(const core::KinematicModel& model, const ControllerParams& params,
                   const core::Vector3& x_d, const core::Vector3& v_d, TaskState& ts) {
  const Eigen::Isometry3d X_WT = core::tipPose(model, ts.data_cmd);
  core::tipJacobian(model, ts.data_cmd, ts.J6);
  ts.J_ee = ts.J6;
  ts.ori_error = rotationError(ts.R_d, X_WT.linear());
  ts.ee_error = x_d + ts.ee_offset - X_WT.translation();
  ts.x_ee.resize(6);
  ts.x_ee.head<3>() = v_d + params.k_ee * ts.ee_error;
  ts.x_ee.tail<3>() = params.k_ori * ts.ori_error;
}

void updateOffsets(const ControllerParams& params, bool with_ns, bool ee_contact, double dt,
                   TaskState& ts) {
  // While the interaction has priority ([T_ic, T_ee], weight w_2) and the human holds the end
  // effector, the human moves it off the primitive; the reference offset follows (o' = -w_2 k_ee
  // e), so the error does not build up and the arm neither fights the human nor snaps back when
  // released: the rest of the primitive runs shifted by the correction ("errors in the motion
  // primitive execution are accumulated", paper Sec. V-A i). A contact elsewhere (the elbow)
  // does not move the reference: T_ee keeps tracking the primitive in the null space of T_ic
  // with whatever error the 4 remaining dimensions leave, and that error vanishes when the
  // contact ends (following it integrated a few millimetres of error into a drift of centimetres
  // that stayed after the push). The null-space point follows while a stack without T_ns is
  // active (w_1 + w_2). Continuous in time: the references stay smooth.
  const WeightVector& w = ts.ttc.weights();
  if (ee_contact) ts.ee_offset -= dt * w(kStackIcEe) * params.k_ee * ts.ee_error;
  if (with_ns) {
    ts.ns_offset -= dt * (w(kStackEeIc) + w(kStackIcEe)) * params.k_ns *
                    (ts.ns_d + ts.ns_offset - ts.ns_x);
  }
}

void computeOriTask(const core::KinematicModel& model, const ControllerParams& params,
                    TaskState& ts) {
  const Eigen::Isometry3d X_WT = core::tipPose(model, ts.data_cmd);
  core::tipJacobian(model, ts.data_cmd, ts.J6);
  ts.J_ori = ts.J6.bottomRows<3>();
  ts.ori_error = rotationError(ts.R_d, X_WT.linear());
  ts.x_ori = params.k_ori * ts.ori_error;
}

void computeIcTask(const core::KinematicModel& model, const ControllerParams& params,
                   double deadband, double dt, TaskState& ts) {
  if (ts.contact.in_contact) {
    ts.ic_body = ts.contact.body;
    ts.ic_p_BC = ts.contact.p_BC;
  }
  core::pointPositionJacobian(model, ts.data_cmd, ts.ic_body, ts.ic_p_BC, ts.J3);
  ts.J_ic = ts.J3;
  core::Vector3 f = ts.contact.in_contact ? ts.contact.f_W : core::Vector3::Zero();
  if (deadband > 0.0) {
    // Continuous dead band: |f| - deadband along f, zero below.
    const double norm = f.norm();
    f = norm > deadband ? core::Vector3(f * ((norm - deadband) / norm)) : core::Vector3::Zero();
  }
  // Eq. (6), x_dot_ic = c f_e, through a first-order lag of time constant ic_time_constant (an
  // admittance with virtual mass ic_time_constant / c): the thresholded contact detection makes
  // f_e jump when a contact starts or ends, and the lag keeps the task reference continuous.
  const core::Vector3 target = params.c * f;
  if (params.ic_time_constant <= 0.0) {
    ts.xdot_ic = target;
  } else if (dt > 0.0) {
    ts.xdot_ic += (1.0 - std::exp(-dt / params.ic_time_constant)) * (target - ts.xdot_ic);
  }
  ts.x_ic = ts.xdot_ic;
}

void computeNsTask(const core::KinematicModel& model, const ControllerParams& params,
                   const PrimitiveTrajectory& ns, double t, TaskState& ts) {
  core::Vector3 v;
  sampleHermite(ns, t, ts.ns_d, v);
  ts.ns_x = core::pointPosition(ts.data_cmd, ns.body, ns.p_BP);
  core::pointPositionJacobian(model, ts.data_cmd, ns.body, ns.p_BP, ts.J3);
  ts.J_ns = ts.J3;
  ts.x_ns = v + params.k_ns * (ts.ns_d + ts.ns_offset - ts.ns_x);
}

void solveStacks(bool with_ns, TaskState& ts) {
  // Stacks 0 and 1 share their first level T_ee: solve it once and copy.
  StackSolver* s = ts.solver;
  s[kStackEe].reset();
  s[kStackEe].addLevel(ts.J_ee, ts.x_ee);
  s[kStackEeIc] = s[kStackEe];
  s[kStackEeIc].addLastLevel(ts.J_ic, ts.x_ic);
  if (with_ns) s[kStackEe].addLastLevel(ts.J_ns, ts.x_ns);
  s[kStackIcEe].reset();
  s[kStackIcEe].addLevel(ts.J_ic, ts.x_ic);
  s[kStackIcEe].addLastLevel(ts.J_ee, ts.x_ee);
}

void solveTeachStack(TaskState& ts) {
  StackSolver& s = ts.solver[kStackIcEe];
  s.reset();
  s.addLevel(ts.J_ic, ts.x_ic);
  s.addLastLevel(ts.J_ori, ts.x_ori);
  ts.qdot = s.qdot();
}

void blend(double dt, TaskState& ts) {
  ts.ttc.step(ts.desired, dt);
  if (ts.hard_switch) {
    ts.qdot = ts.solver[ts.desired].qdot();
    return;
  }
  const WeightVector& w = ts.ttc.weights();
  ts.qdot.setZero(ts.qdot.size());
  for (int i = 0; i < kNumStacks; ++i) ts.qdot += w(i) * ts.solver[i].qdot();
}

bool applyLimits(const ControllerParams& params, const core::JointVector& q_cmd, double dt,
                 TaskState& ts) {
  const int n = static_cast<int>(ts.qdot.size());
  core::JointVector& qdot = ts.qdot;
  bool limited = false;
  // 1. Uniform scaling to the velocity limits (direction kept, so the TTC bound still holds).
  double scale = 1.0;
  for (int j = 0; j < n; ++j) scale = std::max(scale, std::abs(qdot(j)) / ts.vel_limit(j));
  // std::max and the comparisons below pass NaN through: a non-finite velocity is never used.
  if (!std::isfinite(scale) || !qdot.allFinite()) {
    qdot.setZero(n);
    limited = true;
  } else if (scale > 1.0) {
    qdot /= scale;
    limited = true;
  }
  if (dt > 0.0) {
    // 2. Acceleration bound per joint.
    const double dv = params.max_acceleration * dt;
    for (int j = 0; j < n; ++j) {
      const double change = qdot(j) - ts.qdot_prev(j);
      if (std::abs(change) > dv) {
        qdot(j) = ts.qdot_prev(j) + std::copysign(dv, change);
        limited = true;
      }
    }
    // 3. Position limits (a command already outside them may only move inwards).
    for (int j = 0; j < n; ++j) {
      const double next = q_cmd(j) + qdot(j) * dt;
      const double lo = std::min(ts.lower(j), q_cmd(j));
      const double hi = std::max(ts.upper(j), q_cmd(j));
      if (next < lo || next > hi) {
        qdot(j) = (std::clamp(next, lo, hi) - q_cmd(j)) / dt;
        limited = true;
      }
    }
  }
  ts.qdot_prev = qdot;
  return limited;
}

}  // namespace kitt::controller
