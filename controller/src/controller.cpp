#include "kitt/controller/controller.hpp"

#include <algorithm>
#include <cmath>

#include "kitt/core/check.hpp"

namespace kitt::controller {

namespace {

constexpr int kFaultAfterBadInputs = 10;
constexpr double kApproachSkipDistance = 1e-4;  // m: closer than this, no approach segment

core::Vector3 rotationError(const core::Matrix3& R_d, const core::Matrix3& R) {
  const Eigen::AngleAxisd aa(R_d * R.transpose());
  return aa.angle() * aa.axis();
}

bool allFinite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

}  // namespace

const char* Controller::stackName(int stack) {
  switch (stack) {
    case kStackEe: return "[Tee]";
    case kStackEeIc: return "[Tee,Tic]";
    case kStackIcEe: return "[Tic,Tee]";
    default: return "?";
  }
}

Controller::Controller(const core::KinematicModel& model, const ControllerParams& params)
    : model_(model),
      params_(params),
      n_(model.numJoints()),
      data_cmd_(model),
      data_msr_(model),
      estimator_(model),
      ttc_(kNumStacks, (validate(params, model.numJoints()), params.ttc), kStackEe),
      solver_{StackSolver(model.numJoints(), params.ik_eps),
              StackSolver(model.numJoints(), params.ik_eps),
              StackSolver(model.numJoints(), params.ik_eps)} {
  vel_limit_ = model.velocityLimits() * params_.velocity_scale;
  lower_ = model.lowerLimits().array() + params_.position_margin;
  upper_ = model.upperLimits().array() - params_.position_margin;
  for (int j = 0; j < n_; ++j) {
    if (lower_(j) > upper_(j)) {
      throw core::ConfigError("controller parameter 'position_margin' = " +
                              std::to_string(params_.position_margin) + ": larger than half the " +
                              "range of joint " + model.jointName(j));
    }
  }
  q_cmd_.setZero(n_);
  qdot_.setZero(n_);
  qdot_prev_.setZero(n_);
  q_hold_.setZero(n_);
  q_msr_.setZero(n_);
  tau_cmd_.setZero(n_);
  home_from_.setZero(n_);
  J6_.setZero(6, n_);
  J3_.setZero(3, n_);
  J_ee_.setZero(6, n_);
  J_ic_.setZero(3, n_);
  J_ns_.setZero(3, n_);
  J_ori_.setZero(3, n_);
  x_ee_.setZero(6);
  x_ic_.setZero(3);
  x_ns_.setZero(3);
  x_ori_.setZero(3);
  const size_t capacity =
      static_cast<size_t>(std::ceil(params_.max_record_time / params_.record_period)) + 2;
  rec_q_.assign(capacity, core::JointVector::Zero(n_));
  first_touch_.assign(static_cast<size_t>(model.numBodies()), -1.0);
  touch_time_.assign(static_cast<size_t>(model.numBodies()), 0.0);
  tip_body_ = model.link(model.tipLink()).body;
  p_BT_ = model.link(model.tipLink()).X_BL.translation();
  ic_body_ = tip_body_;
  ic_p_BC_ = p_BT_;
  // End-effector bodies: those whose end point lies on the axes of every joint after them, so it
  // moves rigidly with the flange (on the LWR the wrist centre, the end of link_5, and the
  // flange). A contact there is a contact on the end effector: it can only be corrected through
  // the end-effector primitive (with the orientation held, no null-space motion moves it), and
  // the force estimate cannot always tell these points apart (force_estimation.hpp).
  ee_body_.assign(static_cast<size_t>(model.numBodies()), false);
  core::KinematicData probe(model);
  for (int b = 1; b < model.numBodies(); ++b) {
    bool rigid = true;
    for (const double angle : {0.0, 0.37}) {
      core::forwardKinematics(model, probe, Eigen::VectorXd::Constant(n_, angle));
      const core::Vector3 p = core::pointPosition(probe, b, model.bodyEndPoint(b));
      for (int j = b; j < n_; ++j) {
        const core::Vector3 r = p - probe.p_WJ[static_cast<size_t>(j)];
        if (r.cross(probe.axis_W[static_cast<size_t>(j)]).norm() > 1e-6) rigid = false;
      }
    }
    ee_body_[static_cast<size_t>(b)] = rigid;
  }
}

bool Controller::corrected(int body) const {
  const auto b = static_cast<size_t>(body);
  return b < first_touch_.size() && first_touch_[b] >= 0.0 &&
         touch_time_[b] >= params_.min_correction_time;
}

bool Controller::isEndEffectorBody(int body) const {
  return body > 0 && body < model_.numBodies() && ee_body_[static_cast<size_t>(body)];
}

const PrimitiveTrajectory* Controller::executing() const {
  return (mode_ == Mode::kExecute || mode_ == Mode::kImpedance) ? &exec_ee_ : nullptr;
}

const PrimitiveTrajectory* Controller::executingNullSpace() const {
  return (mode_ == Mode::kExecute && exec_has_ns_) ? &exec_ns_ : nullptr;
}

// ---------------------------------------------------------------------------------------------
// Step

StepStatus Controller::step(const core::RobotStatus& status, StepOutput& out) {
  KITT_DEMAND(status.numJoints() == n_);
  ++counters_.steps;
  consecutive_bad_ = 0;
  double dt = 0.0;
  if (!initialized_) {
    q_cmd_ = status.q;
    q_hold_ = status.q;
    qdot_.setZero(n_);
    qdot_prev_.setZero(n_);
    initialized_ = true;
  } else if (status.utime > last_utime_) {
    dt = std::min(static_cast<double>(status.utime - last_utime_) * 1e-6, params_.max_dt);
  }
  last_utime_ = status.utime;
  q_msr_ = status.q;

  core::forwardKinematics(model_, data_cmd_, q_cmd_);
  core::forwardKinematics(model_, data_msr_, status.q);
  estimator_.estimate(model_, data_msr_, status.tau_ext, params_.force, contact_);
  force_norm_ = contact_.in_contact ? contact_.f_W.norm() : 0.0;

  const Eigen::Isometry3d X_WT_cmd = core::tipPose(model_, data_cmd_);
  x_d_ = X_WT_cmd.translation();
  ori_error_.setZero();
  out.ns_active = false;
  limited_ = false;

  switch (mode_) {
    case Mode::kIdle:
    case Mode::kFault:
      holdVelocity();
      ttc_.step(kStackEe, dt);
      desired_ = kStackEe;
      break;
    case Mode::kExecute:
      executeStep(status, dt, out);
      break;
    case Mode::kTeach:
      teachStep(status, dt);
      break;
    case Mode::kWaitGrasp:
    case Mode::kWaitRelease:
      waitStep(status, dt);
      break;
    case Mode::kHome:
      homeStep(dt);
      break;
    case Mode::kImpedance:
      impedanceStep(status, dt, out);
      break;
  }

  out.command.utime = status.utime;
  if (mode_ == Mode::kImpedance) {
    out.command.has_position = false;
    out.command.has_torque = true;
    out.command.tau = tau_cmd_;
    out.command.q = q_cmd_;
  } else {
    if (applyLimits(dt)) limited_ = true;
    if (dt > 0.0) q_cmd_ += qdot_ * dt;
    out.command.has_position = true;
    out.command.has_torque = false;
    out.command.q = q_cmd_;
    out.command.tau.setZero(n_);
  }
  if (limited_) ++counters_.limited_steps;
  fillOutput(out);
  return limited_ ? StepStatus::kLimited : StepStatus::kOk;
}

StepStatus Controller::holdStep(int64_t utime, StepOutput& out) {
  ++counters_.rejected_inputs;
  if (!initialized_) return StepStatus::kUninitialized;
  if (++consecutive_bad_ >= kFaultAfterBadInputs && mode_ != Mode::kFault) {
    // Persistent bad input: stop what runs and hold (FAULT until the next command).
    phase_ = Phase::kNone;
    recording_ = false;
    mode_ = Mode::kFault;
    q_hold_ = q_cmd_;
  }
  qdot_.setZero(n_);
  qdot_prev_.setZero(n_);
  out.command.utime = utime;
  if (mode_ == Mode::kImpedance) {
    // Torque mode: no position to hold; zero additional torque (gravity compensation only) is
    // the robot's own safe behaviour for one cycle.
    out.command.has_position = false;
    out.command.has_torque = true;
    out.command.tau.setZero(n_);
  } else {
    out.command.has_position = true;
    out.command.has_torque = false;
    out.command.q = q_cmd_;
  }
  fillOutput(out);
  return StepStatus::kHeld;
}

void Controller::fillOutput(StepOutput& out) const {
  out.mode = mode_;
  out.weights = ttc_.weights();
  out.desired_stack = desired_;
  out.contact = contact_;
  out.force_norm = force_norm_;
  out.ee_desired = x_d_;
  out.ee_measured = core::tipPose(model_, data_msr_).translation();
  out.ee_commanded = core::tipPose(model_, data_cmd_).translation();
  out.ee_error = (out.ee_desired - out.ee_measured).norm();
  out.ori_error = ori_error_;
  out.ns_body = out.ns_active ? exec_ns_.body : -1;
  if (out.ns_active) {
    out.ns_desired = ns_d_ + ns_offset_;
    out.ns_measured = core::pointPosition(data_msr_, exec_ns_.body, exec_ns_.p_BP);
    out.ns_error = (out.ns_desired - out.ns_measured).norm();
  } else {
    out.ns_error = 0.0;
  }
  out.execution_time = (phase_ == Phase::kRun) ? t_exec_ : 0.0;
  out.qdot = qdot_;
  for (int i = 0; i < kNumStacks; ++i) out.stack_qdot[i] = solver_[i].qdot();
  out.limited = limited_;
  out.demonstrations_ready = pending_ != PendingKind::kNone;
}

// ---------------------------------------------------------------------------------------------
// Tasks and stacks

void Controller::updateDesiredStack(double f) {
  // Table I with a hysteresis band below each threshold.
  const double h = params_.hysteresis;
  const int up = f >= params_.fs ? kStackIcEe : (f >= params_.fi ? kStackEeIc : kStackEe);
  const int down =
      f >= params_.fs - h ? kStackIcEe : (f >= params_.fi - h ? kStackEeIc : kStackEe);
  if (up > desired_) {
    desired_ = up;
  } else if (down < desired_) {
    desired_ = down;
  }
}

void Controller::computeEeTask(const core::Vector3& x_d, const core::Vector3& v_d) {
  const Eigen::Isometry3d X_WT = core::tipPose(model_, data_cmd_);
  core::tipJacobian(model_, data_cmd_, J6_);
  J_ee_ = J6_;
  ori_error_ = rotationError(R_d_, X_WT.linear());
  ee_error_ = x_d + ee_offset_ - X_WT.translation();
  x_ee_.resize(6);
  x_ee_.head<3>() = v_d + params_.k_ee * ee_error_;
  x_ee_.tail<3>() = params_.k_ori * ori_error_;
}

void Controller::updateOffsets(double dt) {
  // While the interaction has priority ([T_ic, T_ee], weight w_2) the human moves the end
  // effector off the primitive; the reference offset follows (o' = -w_2 k_ee e), so the error
  // does not build up and the arm neither fights the human nor snaps back when released: the
  // rest of the primitive runs shifted by the correction ("errors in the motion primitive
  // execution are accumulated", paper Sec. V-A i). The null-space point likewise follows while
  // a stack without T_ns is active (w_1 + w_2). Continuous in time: the references stay smooth.
  const WeightVector& w = ttc_.weights();
  ee_offset_ -= dt * w(kStackIcEe) * params_.k_ee * ee_error_;
  if (exec_has_ns_) {
    ns_offset_ -= dt * (w(kStackEeIc) + w(kStackIcEe)) * params_.k_ns * (ns_d_ + ns_offset_ - ns_x_);
  }
}

void Controller::computeOriTask() {
  const Eigen::Isometry3d X_WT = core::tipPose(model_, data_cmd_);
  core::tipJacobian(model_, data_cmd_, J6_);
  J_ori_ = J6_.bottomRows<3>();
  ori_error_ = rotationError(R_d_, X_WT.linear());
  x_ori_ = params_.k_ori * ori_error_;
}

void Controller::computeIcTask(double deadband, double dt) {
  if (contact_.in_contact) {
    ic_body_ = contact_.body;
    ic_p_BC_ = contact_.p_BC;
  }
  core::pointPositionJacobian(model_, data_cmd_, ic_body_, ic_p_BC_, J3_);
  J_ic_ = J3_;
  core::Vector3 f = contact_.in_contact ? contact_.f_W : core::Vector3::Zero();
  if (deadband > 0.0) {
    // Continuous dead band: |f| - deadband along f, zero below.
    const double norm = f.norm();
    f = norm > deadband ? core::Vector3(f * ((norm - deadband) / norm)) : core::Vector3::Zero();
  }
  // Eq. (6), x_dot_ic = c f_e, through a first-order lag of time constant ic_time_constant (an
  // admittance with virtual mass ic_time_constant / c): the thresholded contact detection makes
  // f_e jump when a contact starts or ends, and the lag keeps the task reference continuous.
  const core::Vector3 target = params_.c * f;
  if (params_.ic_time_constant <= 0.0) {
    xdot_ic_ = target;
  } else if (dt > 0.0) {
    xdot_ic_ += (1.0 - std::exp(-dt / params_.ic_time_constant)) * (target - xdot_ic_);
  }
  x_ic_ = xdot_ic_;
}

void Controller::computeNsTask(double t) {
  core::Vector3 v;
  sampleHermite(exec_ns_, t, ns_d_, v);
  ns_x_ = core::pointPosition(data_cmd_, exec_ns_.body, exec_ns_.p_BP);
  core::pointPositionJacobian(model_, data_cmd_, exec_ns_.body, exec_ns_.p_BP, J3_);
  J_ns_ = J3_;
  x_ns_ = v + params_.k_ns * (ns_d_ + ns_offset_ - ns_x_);
}

void Controller::solveStacks(bool with_ns) {
  // Stacks 0 and 1 share their first level T_ee: solve it once and copy.
  solver_[kStackEe].reset();
  solver_[kStackEe].addLevel(J_ee_, x_ee_);
  solver_[kStackEeIc] = solver_[kStackEe];
  solver_[kStackEeIc].addLevel(J_ic_, x_ic_);
  if (with_ns) solver_[kStackEe].addLevel(J_ns_, x_ns_);
  solver_[kStackIcEe].reset();
  solver_[kStackIcEe].addLevel(J_ic_, x_ic_);
  solver_[kStackIcEe].addLevel(J_ee_, x_ee_);
}

void Controller::blend(double dt) {
  ttc_.step(desired_, dt);
  if (hard_switch_) {
    qdot_ = solver_[desired_].qdot();
    return;
  }
  const WeightVector& w = ttc_.weights();
  qdot_.setZero(n_);
  for (int i = 0; i < kNumStacks; ++i) qdot_ += w(i) * solver_[i].qdot();
}

void Controller::holdVelocity() { qdot_ = params_.k_hold * (q_hold_ - q_cmd_); }

bool Controller::applyLimits(double dt) {
  bool limited = false;
  // 1. Uniform scaling to the velocity limits (direction kept).
  double scale = 1.0;
  for (int j = 0; j < n_; ++j) scale = std::max(scale, std::abs(qdot_(j)) / vel_limit_(j));
  // std::max and the comparisons below pass NaN through: a non-finite velocity is never used.
  if (!std::isfinite(scale) || !qdot_.allFinite()) {
    qdot_.setZero(n_);
    limited = true;
  } else if (scale > 1.0) {
    qdot_ /= scale;
    limited = true;
  }
  if (dt > 0.0) {
    // 2. Acceleration bound per joint.
    const double dv = params_.max_acceleration * dt;
    for (int j = 0; j < n_; ++j) {
      const double change = qdot_(j) - qdot_prev_(j);
      if (std::abs(change) > dv) {
        qdot_(j) = qdot_prev_(j) + std::copysign(dv, change);
        limited = true;
      }
    }
    // 3. Position limits (a command already outside them may only move inwards).
    for (int j = 0; j < n_; ++j) {
      const double next = q_cmd_(j) + qdot_(j) * dt;
      const double lo = std::min(lower_(j), q_cmd_(j));
      const double hi = std::max(upper_(j), q_cmd_(j));
      if (next < lo || next > hi) {
        qdot_(j) = (std::clamp(next, lo, hi) - q_cmd_(j)) / dt;
        limited = true;
      }
    }
  }
  qdot_prev_ = qdot_;
  return limited;
}

// ---------------------------------------------------------------------------------------------
// Modes

void Controller::trajectoryAt(double t, core::Vector3& x, core::Vector3& v) const {
  sampleHermite(exec_ee_, t, x, v);
  // Grasp and release offsets blended by a quintic in time: zero extra velocity at both ends.
  double s = 0.0;
  double s_dot = 0.0;
  quinticScaling(t, exec_ee_.duration(), s, s_dot);
  x += (1.0 - s) * start_offset_ + s * end_offset_;
  v += s_dot * (end_offset_ - start_offset_);
}

bool Controller::referenceStep(double dt, core::Vector3& x, core::Vector3& v) {
  if (phase_ == Phase::kApproach) {
    t_approach_ += dt;
    double s = 0.0;
    double s_dot = 0.0;
    quinticScaling(t_approach_, approach_T_, s, s_dot);
    const core::Vector3 to = exec_ee_.position.front() + start_offset_;
    x = approach_from_ + s * (to - approach_from_);
    v = s_dot * (to - approach_from_);
    if (t_approach_ >= approach_T_) startRun();
    return false;
  }
  trajectoryAt(t_exec_, x, v);
  return true;
}

void Controller::executeStep(const core::RobotStatus& status, double dt, StepOutput& out) {
  core::Vector3 x_d;
  core::Vector3 v_d;
  const double t = t_exec_;
  const bool running = referenceStep(dt, x_d, v_d);
  x_d_ = x_d;
  updateDesiredStack(force_norm_);
  if (!running) desired_ = kStackEe;  // approach: the primitive's task only
  computeEeTask(x_d, v_d);
  computeIcTask(params_.ic_deadband, dt);
  const bool with_ns = running && exec_has_ns_;
  if (with_ns) {
    computeNsTask(t);
    out.ns_active = true;
  }
  solveStacks(with_ns);
  blend(dt);
  x_d_ = x_d + ee_offset_;
  if (!running) return;
  updateOffsets(dt);
  if (desired_ != kStackEe && contact_.in_contact && contact_.body >= 0) {
    double& first = first_touch_[static_cast<size_t>(contact_.body)];
    if (first < 0.0) first = t;
    touch_time_[static_cast<size_t>(contact_.body)] += dt;
  }
  record(status.q, t);
  t_exec_ += dt;
  if (t_exec_ > exec_ee_.duration() + 0.5 * params_.record_period) finishRun(status.utime);
}

void Controller::record(const core::JointVector& q, double t) {
  if (t + 1e-9 < rec_next_ || rec_count_ >= rec_q_.size()) return;
  rec_q_[rec_count_++] = q;
  rec_next_ += params_.record_period;
}

void Controller::teachStep(const core::RobotStatus& status, double dt) {
  computeIcTask(params_.ic_deadband, dt);
  computeOriTask();
  solver_[kStackIcEe].reset();
  solver_[kStackIcEe].addLevel(J_ic_, x_ic_);
  solver_[kStackIcEe].addLevel(J_ori_, x_ori_);
  qdot_ = solver_[kStackIcEe].qdot();
  ttc_.step(kStackIcEe, dt);
  desired_ = kStackIcEe;
  if (recording_) {
    record(status.q, rec_time_);
    rec_time_ += dt;
  }
}

void Controller::waitStep(const core::RobotStatus& status, double dt) {
  teachStep(status, dt);
  // A touch of the end-effector link that ends (|f_e| below fi - h for touch_release_time)
  // sets the grasp (release) position to where the end effector then is (paper Sec. V-A).
  const bool ee_touch =
      contact_.in_contact && isEndEffectorBody(contact_.body) && force_norm_ >= params_.fi;
  if (ee_touch) {
    touching_ = true;
    untouched_time_ = 0.0;
    return;
  }
  if (!touching_) return;
  if (force_norm_ >= params_.fi - params_.hysteresis) {
    untouched_time_ = 0.0;
    return;
  }
  untouched_time_ += dt;
  if (untouched_time_ < params_.touch_release_time) return;
  touching_ = false;
  const core::Vector3 p = core::tipPose(model_, data_msr_).translation();
  if (mode_ == Mode::kWaitGrasp) {
    grasp_ = p;
    grasp_set_ = true;
    enterExecuteStart();
  } else {
    release_ = p;
    release_set_ = true;
    enterIdle();
  }
}

void Controller::homeStep(double dt) {
  t_home_ += dt;
  double s = 0.0;
  double s_dot = 0.0;
  quinticScaling(t_home_, home_T_, s, s_dot);
  const core::JointVector target = home_from_ + s * (params_.home - home_from_);
  qdot_ = s_dot * (params_.home - home_from_) + params_.k_hold * (target - q_cmd_);
  ttc_.step(kStackEe, dt);
  desired_ = kStackEe;
  if (t_home_ >= home_T_) {
    q_hold_ = params_.home;
    mode_ = Mode::kIdle;
  }
}

void Controller::impedanceStep(const core::RobotStatus& status, double dt, StepOutput& out) {
  core::Vector3 x_d;
  core::Vector3 v_d;
  const bool running = referenceStep(dt, x_d, v_d);
  x_d_ = x_d;
  if (running) t_exec_ += dt;
  // Cartesian impedance at the flange on the measured state (paper Fig. 6): F = S e - D e_dot,
  // S = k I, D = 2 d sqrt(k) I, M = S_r e_o - D_r w, tau = J^T [F; M] - d_q q_dot. D_r and d_q
  // act on the light wrist joints and are kept small (params.hpp: explicit damping stability).
  const Eigen::Isometry3d X_WT = core::tipPose(model_, data_msr_);
  core::tipJacobian(model_, data_msr_, J6_);
  const core::Vector6 twist = J6_ * status.qd;
  const double k = params_.impedance_stiffness;
  const double d = 2.0 * params_.impedance_damping_ratio * std::sqrt(k);
  const double kr = params_.impedance_rot_stiffness;
  const double dr = params_.impedance_rot_damping;
  ori_error_ = rotationError(R_d_, X_WT.linear());
  core::Vector6 wrench;
  wrench.head<3>() = k * (x_d - X_WT.translation()) + d * (v_d - twist.head<3>());
  wrench.tail<3>() = kr * ori_error_ - dr * twist.tail<3>();
  tau_cmd_ = J6_.transpose() * wrench - params_.impedance_joint_damping * status.qd;
  const core::JointVector effort = model_.effortLimits();
  for (int j = 0; j < n_; ++j) {
    if (std::abs(tau_cmd_(j)) > effort(j)) {
      tau_cmd_(j) = std::copysign(effort(j), tau_cmd_(j));
      limited_ = true;
    }
    if (!std::isfinite(tau_cmd_(j))) tau_cmd_(j) = 0.0;
  }
  // The position command follows the measured arm, so a STOP holds where the arm is.
  q_cmd_ = status.q;
  qdot_.setZero(n_);
  qdot_prev_.setZero(n_);
  ttc_.step(kStackEe, dt);
  desired_ = kStackEe;
  (void)out;
  // The run ends like a TTC execution's; the arm is then held by position where it is (the
  // comparison mode records nothing and never waits for a release touch).
  if (running && t_exec_ > exec_ee_.duration() + 0.5 * params_.record_period) {
    phase_ = Phase::kNone;
    enterIdle();
  }
}

void Controller::enterIdle() {
  mode_ = Mode::kIdle;
  phase_ = Phase::kNone;
  q_hold_ = q_cmd_;
  desired_ = kStackEe;
}

void Controller::enterExecuteStart() {
  const core::Vector3 start = grasp_set_ ? grasp_ : exec_ee_.position.front();
  start_offset_ = start - exec_ee_.position.front();
  end_offset_ = release_set_ ? core::Vector3(release_ - exec_ee_.position.back())
                             : core::Vector3::Zero();
  core::forwardKinematics(model_, data_cmd_, q_cmd_);
  const Eigen::Isometry3d X_WT = core::tipPose(model_, data_cmd_);
  R_d_ = X_WT.linear();  // orientation held constant, fixed at the start of the execution
  approach_from_ = X_WT.translation();
  const double dist = (start - approach_from_).norm();
  approach_T_ = std::max(params_.approach_min_time, 1.875 * dist / params_.approach_speed);
  t_approach_ = 0.0;
  // A new execution starts without the previous one's correction shift: the approach targets
  // the primitive's own start.
  ee_offset_.setZero();
  ns_offset_.setZero();
  mode_ = exec_impedance_ ? Mode::kImpedance : Mode::kExecute;
  ttc_.reset(kStackEe);
  desired_ = kStackEe;
  if (dist < kApproachSkipDistance) {
    startRun();
  } else {
    phase_ = Phase::kApproach;
  }
}

void Controller::startRun() {
  xdot_ic_.setZero();
  phase_ = Phase::kRun;
  ee_offset_.setZero();
  ns_offset_.setZero();
  t_exec_ = 0.0;
  rec_count_ = 0;
  rec_next_ = 0.0;
  std::fill(first_touch_.begin(), first_touch_.end(), -1.0);
  std::fill(touch_time_.begin(), touch_time_.end(), 0.0);
}

void Controller::finishRun(int64_t utime) {
  phase_ = Phase::kNone;
  bool touched = false;
  for (size_t b = 0; b < first_touch_.size(); ++b) touched = touched || corrected(static_cast<int>(b));
  if (touched && rec_count_ >= 2) {
    pending_ = PendingKind::kRefinement;
    pending_utime_ = utime;
  }
  if (params_.touch_targets && !release_set_) {
    mode_ = Mode::kWaitRelease;
    touching_ = false;
    untouched_time_ = 0.0;
  } else {
    enterIdle();
  }
}

// ---------------------------------------------------------------------------------------------
// Commands, primitives, demonstrations (not RT)

CommandResult Controller::applyCommand(const kitt::teach_command_t& command) {
  using T = kitt::teach_command_t;
  auto reject = [&]() {
    ++counters_.rejected_commands;
    return CommandResult::kRejected;
  };
  auto taken = [&](CommandResult r) {
    last_sequence_ = command.sequence;
    return r;
  };
  const bool busy = mode_ == Mode::kExecute || mode_ == Mode::kImpedance ||
                    mode_ == Mode::kWaitGrasp || mode_ == Mode::kWaitRelease ||
                    mode_ == Mode::kHome || recording_;
  switch (command.command) {
    case T::TEACH: {
      if (!initialized_ || busy) return reject();
      core::forwardKinematics(model_, data_cmd_, q_cmd_);
      R_d_ = core::tipPose(model_, data_cmd_).linear();
      mode_ = Mode::kTeach;
      phase_ = Phase::kNone;
      xdot_ic_.setZero();
      return taken(CommandResult::kOk);
    }
    case T::RECORD_START: {
      if (mode_ != Mode::kTeach || recording_) return reject();
      const std::string name = command.primitive.empty() ? "ee" : command.primitive;
      if (name != "ee") {
        const int body = model_.findBody(name);
        if (body <= 0 || model_.bodyName(body) != name) return reject();
      }
      rec_primitive_ = name;
      recording_ = true;
      rec_count_ = 0;
      rec_next_ = 0.0;
      rec_time_ = 0.0;
      return taken(CommandResult::kOk);
    }
    case T::RECORD_STOP: {
      if (!recording_) return reject();
      recording_ = false;
      if (rec_count_ < 2) return reject();
      pending_ = PendingKind::kBatch;
      pending_utime_ = last_utime_;
      return taken(CommandResult::kOk);
    }
    case T::EXECUTE: {
      if (!initialized_ || busy) return reject();
      if (!command.primitive.empty() && command.primitive != "ee") return reject();
      bool impedance = false;
      for (int i = 0; i < command.num_params; ++i) {
        if (command.param_names[static_cast<size_t>(i)] == "impedance") {
          impedance = command.param_values[static_cast<size_t>(i)] != 0.0;
        } else {
          return reject();
        }
      }
      const PrimitiveTrajectory* ee = nullptr;
      const PrimitiveTrajectory* ns = nullptr;
      for (const PrimitiveTrajectory& p : library_) {
        if (p.name == "ee") {
          ee = &p;
        } else {
          ns = &p;  // library_ keeps receipt order: the last is the newest null-space primitive
        }
      }
      if (ee == nullptr) return reject();
      // The newest versions are taken now and kept for the whole execution.
      exec_ee_ = *ee;
      exec_has_ns_ = ns != nullptr && !impedance;
      if (exec_has_ns_) exec_ns_ = *ns;
      exec_impedance_ = impedance;
      pending_ = pending_ == PendingKind::kRefinement ? PendingKind::kRefinement : pending_;
      if (params_.touch_targets && !grasp_set_ && !impedance) {
        core::forwardKinematics(model_, data_cmd_, q_cmd_);
        R_d_ = core::tipPose(model_, data_cmd_).linear();
        mode_ = Mode::kWaitGrasp;
        touching_ = false;
        untouched_time_ = 0.0;
      } else {
        enterExecuteStart();
      }
      return taken(CommandResult::kOk);
    }
    case T::STOP: {
      recording_ = false;
      if (mode_ == Mode::kImpedance && initialized_) q_cmd_ = q_msr_;
      qdot_prev_.setZero(n_);
      enterIdle();
      return taken(CommandResult::kOk);
    }
    case T::HOME: {
      if (!initialized_ || busy) return reject();
      home_from_ = q_cmd_;
      const double distance = (params_.home - q_cmd_).cwiseAbs().maxCoeff();
      home_T_ = std::max(params_.home_min_time, 1.875 * distance / params_.home_speed);
      t_home_ = 0.0;
      mode_ = Mode::kHome;
      phase_ = Phase::kNone;
      return taken(CommandResult::kOk);
    }
    case T::SET_PARAMS: {
      ControllerParams next = params_;
      const size_t count = static_cast<size_t>(std::max(0, command.num_params));
      if (command.param_names.size() < count || command.param_values.size() < count) {
        ++counters_.rejected_commands;
        return CommandResult::kBadParam;
      }
      for (size_t i = 0; i < count; ++i) {
        if (setParam(next, command.param_names[i], command.param_values[i]) !=
            SetParamResult::kOk) {
          ++counters_.rejected_commands;
          return CommandResult::kBadParam;
        }
      }
      if (!validLive(next, n_)) {
        ++counters_.rejected_commands;
        return CommandResult::kBadParam;
      }
      params_ = next;
      ttc_.setPole(params_.ttc.pole);
      for (StackSolver& s : solver_) s.setEps(params_.ik_eps);
      vel_limit_ = model_.velocityLimits() * params_.velocity_scale;
      return taken(CommandResult::kOk);
    }
    case T::CLEAR_TARGETS:
      grasp_set_ = false;
      release_set_ = false;
      return taken(CommandResult::kOk);
    case T::FIT:
    case T::RESET:
      return taken(CommandResult::kIgnored);
    default:
      return reject();
  }
}

bool Controller::setPrimitive(const kitt::primitive_t& msg) {
  auto reject = [&]() {
    ++counters_.rejected_primitives;
    return false;
  };
  if (msg.dim != 3 || msg.num_samples < 2 || !(msg.sample_period > 0.0) ||
      !std::isfinite(msg.sample_period) || msg.position.size() != static_cast<size_t>(msg.num_samples) ||
      msg.velocity.size() != static_cast<size_t>(msg.num_samples)) {
    return reject();
  }
  if (static_cast<double>(msg.num_samples - 1) * msg.sample_period > params_.max_record_time) {
    return reject();
  }
  PrimitiveTrajectory p;
  p.name = msg.name;
  p.version = msg.version;
  p.sample_period = msg.sample_period;
  p.point_in_link = core::Vector3(msg.point_in_link[0], msg.point_in_link[1], msg.point_in_link[2]);
  if (!p.point_in_link.allFinite()) return reject();
  if (msg.name == "ee") {
    p.body = tip_body_;
    p.p_BP = p_BT_;
  } else {
    const int link = model_.findLink(msg.name);
    if (link < 0 || model_.link(link).body <= 0) return reject();
    p.body = model_.link(link).body;
    p.p_BP = model_.link(link).X_BL * p.point_in_link;
  }
  p.position.reserve(static_cast<size_t>(msg.num_samples));
  p.velocity.reserve(static_cast<size_t>(msg.num_samples));
  for (int i = 0; i < msg.num_samples; ++i) {
    const auto& x = msg.position[static_cast<size_t>(i)];
    const auto& v = msg.velocity[static_cast<size_t>(i)];
    if (x.size() != 3 || v.size() != 3 || !allFinite(x) || !allFinite(v)) return reject();
    p.position.emplace_back(x[0], x[1], x[2]);
    p.velocity.emplace_back(v[0], v[1], v[2]);
  }
  for (auto it = library_.begin(); it != library_.end(); ++it) {
    if (it->name == p.name) {
      library_.erase(it);
      break;
    }
  }
  library_.push_back(std::move(p));
  return true;
}

void Controller::takeDemonstrations(std::vector<kitt::demonstration_t>& out) {
  if (pending_ == PendingKind::kNone) return;
  core::KinematicData data(model_);
  auto make = [&](const std::string& primitive, int8_t kind, int version, int body,
                  const core::Vector3& p_BP, const core::Vector3& point_in_link,
                  double correction_start) {
    kitt::demonstration_t d;
    d.utime = pending_utime_;
    d.id = primitive + "-" + std::to_string(pending_utime_);
    d.primitive = primitive;
    d.kind = kind;
    d.base_version = version;
    d.source = "kitt-controller";
    for (int i = 0; i < 3; ++i) d.point_in_link[i] = point_in_link(i);
    d.correction_start = correction_start;
    d.sample_period = params_.record_period;
    d.num_samples = static_cast<int32_t>(rec_count_);
    d.num_dims = 3;
    d.dim_names = {"x", "y", "z"};
    d.t.resize(rec_count_);
    d.position.resize(rec_count_);
    for (size_t k = 0; k < rec_count_; ++k) {
      core::forwardKinematics(model_, data, rec_q_[k]);
      const core::Vector3 p = core::pointPosition(data, body, p_BP);
      d.t[k] = static_cast<double>(k) * params_.record_period;
      d.position[k] = {p(0), p(1), p(2)};
    }
    out.push_back(std::move(d));
  };
  if (pending_ == PendingKind::kBatch) {
    if (rec_primitive_ == "ee") {
      make("ee", kitt::demonstration_t::KIND_BATCH, 0, tip_body_, p_BT_, core::Vector3::Zero(),
           -1.0);
    } else {
      const int body = model_.findBody(rec_primitive_);
      const core::Vector3 end = model_.bodyEndPoint(body);
      make(rec_primitive_, kitt::demonstration_t::KIND_BATCH, 0, body, end, end, -1.0);
    }
  } else {
    double first_ee = -1.0;
    for (int b = 1; b < model_.numBodies(); ++b) {
      const double first = first_touch_[static_cast<size_t>(b)];
      if (corrected(b) && isEndEffectorBody(b) && (first_ee < 0.0 || first < first_ee)) {
        first_ee = first;
      }
    }
    if (first_ee >= 0.0) {
      // A correction touching the end effector refines "ee": the executed flange trajectory of
      // the whole execution, correction_start = the first interaction.
      make("ee", kitt::demonstration_t::KIND_REFINEMENT, exec_ee_.version, tip_body_, p_BT_,
           core::Vector3::Zero(), first_ee);
    }
    for (int b = 1; b < model_.numBodies(); ++b) {
      const double first = first_touch_[static_cast<size_t>(b)];
      if (!corrected(b) || isEndEffectorBody(b)) continue;
      {
        // A correction on another link teaches (base_version 0) or refines that link's
        // null-space primitive: the trajectory of its contact point (end of the link).
        const bool refines = exec_has_ns_ && exec_ns_.body == b;
        const core::Vector3 p_BP = refines ? exec_ns_.p_BP : model_.bodyEndPoint(b);
        const core::Vector3 in_link = refines ? exec_ns_.point_in_link : model_.bodyEndPoint(b);
        make(model_.bodyName(b), kitt::demonstration_t::KIND_REFINEMENT,
             refines ? exec_ns_.version : 0, b, p_BP, in_link, first);
      }
    }
  }
  pending_ = PendingKind::kNone;
}

}  // namespace kitt::controller
