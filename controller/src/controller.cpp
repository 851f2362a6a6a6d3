#include "kitt/controller/controller.hpp"

#include <algorithm>
#include <cmath>

#include "kitt/core/check.hpp"
#include "transitions.hpp"

namespace kitt::controller {

namespace {

constexpr int kFaultAfterBadInputs = 10;
constexpr double kApproachSkipDistance = 1e-4;  // m: closer than this, no approach segment

const ControllerParams& validated(const ControllerParams& params, int num_joints) {
  validate(params, num_joints);
  return params;
}

}  // namespace

const char* stackName(int stack) {
  switch (stack) {
    case kStackEe: return "[Tee]";
    case kStackEeIc: return "[Tee,Tic]";
    case kStackIcEe: return "[Tic,Tee]";
    default: return "?";
  }
}

ControllerState::ControllerState(const core::KinematicModel& m, const ControllerParams& params)
    : model(&m), n(m.numJoints()), tasks(m, validated(params, m.numJoints())) {
  for (int j = 0; j < n; ++j) {
    if (tasks.lower(j) > tasks.upper(j)) {
      throw core::ConfigError("controller parameter 'position_margin' = " +
                              std::to_string(params.position_margin) + ": larger than half the " +
                              "range of joint " + m.jointName(j));
    }
  }
  q_cmd.setZero(n);
  q_hold.setZero(n);
  q_msr.setZero(n);
  tau_cmd.setZero(n);
  home_from.setZero(n);
  const size_t capacity =
      static_cast<size_t>(std::ceil(params.max_record_time / params.record_period)) + 2;
  rec_q.assign(capacity, core::JointVector::Zero(n));
  rec_points.assign(capacity * static_cast<size_t>(m.numBodies() + 1), core::Vector3::Zero());
  first_touch.assign(static_cast<size_t>(m.numBodies()), -1.0);
  touch_time.assign(static_cast<size_t>(m.numBodies()), 0.0);
  // End-effector bodies: those whose end point lies on the axes of every joint after them, so it
  // moves rigidly with the flange (on the LWR the wrist centre, the end of link_5, and the
  // flange). A contact there is a contact on the end effector: it can only be corrected through
  // the end-effector primitive (with the orientation held, no null-space motion moves it), and
  // the force estimate cannot always tell these points apart (force_estimation.hpp).
  ee_body.assign(static_cast<size_t>(m.numBodies()), false);
  core::KinematicData probe(m);
  for (int b = 1; b < m.numBodies(); ++b) {
    bool rigid = true;
    for (const double angle : {0.0, 0.37}) {
      core::forwardKinematics(m, probe, Eigen::VectorXd::Constant(n, angle));
      const core::Vector3 p = core::pointPosition(probe, b, m.bodyEndPoint(b));
      for (int j = b; j < n; ++j) {
        const core::Vector3 r = p - probe.p_WJ[static_cast<size_t>(j)];
        if (r.cross(probe.axis_W[static_cast<size_t>(j)]).norm() > 1e-6) rigid = false;
      }
    }
    ee_body[static_cast<size_t>(b)] = rigid;
  }
}

bool corrected(const ControllerParams& params, const ControllerState& s, int body) {
  const auto b = static_cast<size_t>(body);
  return b < s.first_touch.size() && s.first_touch[b] >= 0.0 &&
         s.touch_time[b] >= params.min_correction_time;
}

bool isEndEffectorBody(const ControllerState& s, int body) {
  return body > 0 && body < s.model->numBodies() && s.ee_body[static_cast<size_t>(body)];
}

const PrimitiveTrajectory* Controller::executing() const {
  return (state_.mode == Mode::kExecute || state_.mode == Mode::kImpedance) ? &state_.exec_ee
                                                                            : nullptr;
}

const PrimitiveTrajectory* Controller::executingNullSpace() const {
  return (state_.mode == Mode::kExecute && state_.exec_has_ns) ? &state_.exec_ns : nullptr;
}

// ---------------------------------------------------------------------------------------------
// Mode transitions

namespace detail {

void enterIdle(ControllerState& s) {
  s.mode = Mode::kIdle;
  s.phase = Phase::kNone;
  s.tasks.tare.active = false;  // a tare cut short keeps the previous one
  s.q_hold = s.q_cmd;
  s.tasks.desired = kStackEe;
}

void beginTare(const ControllerParams& p, ControllerState& s) {
  if (p.tare_time <= 0.0) return;
  s.q_hold = s.q_cmd;
  startTare(s.tasks);
}

void holdOrientation(ControllerState& s) {
  core::forwardKinematics(*s.model, s.tasks.data_cmd, s.q_cmd);
  s.tasks.R_d = core::tipPose(*s.model, s.tasks.data_cmd).linear();
}

void setGripper(ControllerState& s, bool closed) {
  if (s.gripper_closed == closed) return;
  s.gripper_closed = closed;
  ++s.gripper_changes;
}

namespace {

void startRun(ControllerState& s) {
  // The primitive starts at the grasp position (taught by touch): the gripper takes the part.
  if (s.grasp_set) setGripper(s, true);
  s.tasks.xdot_ic.setZero();
  s.phase = Phase::kRun;
  s.no_contact_time = 0.0;
  s.offset_returning = false;
  s.tasks.ee_offset.setZero();
  s.tasks.ns_offset.setZero();
  s.tasks.ee_interaction = false;
  s.t_exec = 0.0;
  s.rec_count = 0;
  s.rec_next = 0.0;
  std::fill(s.first_touch.begin(), s.first_touch.end(), -1.0);
  std::fill(s.touch_time.begin(), s.touch_time.end(), 0.0);
}

}  // namespace

void enterExecuteStart(const ControllerParams& p, ControllerState& s) {
  const PrimitiveTrajectory& ee = s.exec_ee;
  const core::Vector3 start = s.grasp_set ? s.grasp : ee.position.front();
  s.start_offset = start - ee.position.front();
  s.end_offset = s.release_set && !s.release_follows
                     ? core::Vector3(s.release - ee.position.back())
                     : core::Vector3::Zero();
  core::forwardKinematics(*s.model, s.tasks.data_cmd, s.q_cmd);
  const Eigen::Isometry3d X_WT = core::tipPose(*s.model, s.tasks.data_cmd);
  s.tasks.R_d = X_WT.linear();  // orientation held constant, fixed at the start of the execution
  s.approach_from = X_WT.translation();
  const double dist = (start - s.approach_from).norm();
  s.approach_T = std::max(p.approach_min_time, 1.875 * dist / p.approach_speed);
  s.t_approach = 0.0;
  // A new execution starts without the previous one's correction shift: the approach targets
  // the primitive's own start.
  s.tasks.ee_offset.setZero();
  s.tasks.ns_offset.setZero();
  s.tasks.ee_interaction = false;
  s.mode = s.exec_impedance ? Mode::kImpedance : Mode::kExecute;
  s.tasks.ttc.reset(kStackEe);
  s.tasks.desired = kStackEe;
  if (dist < kApproachSkipDistance) {
    startRun(s);
  } else {
    s.phase = Phase::kApproach;
  }
}

}  // namespace detail

namespace {

using detail::enterExecuteStart;
using detail::enterIdle;
using detail::setGripper;

bool teachesEndEffector(const ControllerParams& p, const ControllerState& s);

void finishRun(const ControllerParams& p, ControllerState& s, int64_t utime) {
  s.phase = Phase::kNone;
  bool touched = false;
  for (size_t b = 0; b < s.first_touch.size(); ++b) {
    touched = touched || corrected(p, s, static_cast<int>(b));
  }
  if (touched && s.rec_count >= 2) {
    s.pending = PendingKind::kRefinement;
    s.pending_utime = utime;
  }
  if (!p.touch_targets) {
    enterIdle(s);
    return;
  }
  if (teachesEndEffector(p, s)) {
    // The human corrected the end effector in this run: where the human leaves it is where the
    // part goes (paper Sec. V-A, the release position set by touch), and the refinement of
    // this run moves the primitive's end there, so later executions release at the
    // primitive's end. A hand still on the end effector carries on: the release waits for it
    // to let go.
    const TaskState& ts = s.tasks;
    s.release_follows = true;
    if (ts.contact.in_contact && isEndEffectorBody(s, ts.contact.body)) {
      s.mode = Mode::kWaitRelease;
      s.touching = true;
      s.untouched_time = 0.0;
      return;
    }
    s.release = core::tipPose(*s.model, ts.data_msr).translation();
    s.release_set = true;
  }
  if (s.release_set) {
    setGripper(s, false);
    enterIdle(s);
  } else {
    s.release_follows = false;
    s.mode = Mode::kWaitRelease;
    s.touching = false;
    s.untouched_time = 0.0;
  }
}

// ---------------------------------------------------------------------------------------------
// Mode steps

void holdVelocity(const ControllerParams& p, ControllerState& s) {
  s.tasks.qdot = p.k_hold * (s.q_hold - s.q_cmd);
}

void trajectoryAt(const ControllerState& s, double t, core::Vector3& x, core::Vector3& v) {
  sampleHermite(s.exec_ee, t, x, v);
  // Grasp and release offsets blended by a quintic in time: zero extra velocity at both ends.
  double u = 0.0;
  double u_dot = 0.0;
  quinticScaling(t, s.exec_ee.duration(), u, u_dot);
  x += (1.0 - u) * s.start_offset + u * s.end_offset;
  v += u_dot * (s.end_offset - s.start_offset);
}

// The end-effector reference of this step; false during the approach segment.
bool referenceStep(ControllerState& s, double dt, core::Vector3& x, core::Vector3& v) {
  if (s.phase == Phase::kApproach) {
    s.t_approach += dt;
    double u = 0.0;
    double u_dot = 0.0;
    quinticScaling(s.t_approach, s.approach_T, u, u_dot);
    const core::Vector3 to = s.exec_ee.position.front() + s.start_offset;
    x = s.approach_from + u * (to - s.approach_from);
    v = u_dot * (to - s.approach_from);
    if (s.t_approach >= s.approach_T) detail::startRun(s);
    return false;
  }
  trajectoryAt(s, s.t_exec, x, v);
  return true;
}

// One recorded sample: the measured configuration and the points of it a demonstration can be
// made of (ControllerState::rec_points), from tasks.data_msr, the forward kinematics of
// status.q computed at the start of this step.
void record(const ControllerParams& p, ControllerState& s, const core::RobotStatus& status,
            double t) {
  if (t + 1e-9 < s.rec_next || s.rec_count >= s.rec_q.size()) return;
  const size_t k = s.rec_count++;
  const size_t capacity = s.rec_q.size();
  const core::KinematicModel& model = *s.model;
  const TaskState& ts = s.tasks;
  s.rec_q[k] = status.q;
  s.rec_points[k] = core::pointPosition(ts.data_msr, ts.tip_body, ts.p_BT);
  for (int b = 1; b < model.numBodies(); ++b) {
    s.rec_points[static_cast<size_t>(b) * capacity + k] =
        core::pointPosition(ts.data_msr, b, model.bodyEndPoint(b));
  }
  if (s.exec_has_ns) {
    s.rec_points[static_cast<size_t>(model.numBodies()) * capacity + k] =
        core::pointPosition(ts.data_msr, s.exec_ns.body, s.exec_ns.p_BP);
  }
  s.rec_next += p.record_period;
}

// This run teaches the end-effector primitive: an end-effector body counts as corrected (the
// rule of the refinement demonstration, takeDemonstrations).
bool teachesEndEffector(const ControllerParams& p, const ControllerState& s) {
  for (size_t b = 0; b < s.touch_time.size(); ++b) {
    const int body = static_cast<int>(b);
    if (isEndEffectorBody(s, body) && corrected(p, s, body)) return true;
  }
  return false;
}

// The end-effector reference's way back to the primitive after an interaction that teaches
// nothing on the end effector (issue 18): offset_release_time without contact starts a quintic
// blend of ee_offset to zero, at approach_speed; its velocity is added to @p v_d so that T_ee
// follows it without lag. A contact stops it where it is. True while it runs.
bool offsetReturnStep(const ControllerParams& p, ControllerState& s, double dt,
                      core::Vector3& v_d) {
  TaskState& ts = s.tasks;
  s.no_contact_time = ts.contact.in_contact ? 0.0 : s.no_contact_time + dt;
  if (!p.ee_offset_return || ts.contact.in_contact) {
    s.offset_returning = false;
    return false;
  }
  if (!s.offset_returning) {
    const bool taught = teachesEndEffector(p, s);
    if (taught || s.no_contact_time < p.offset_release_time || ts.ee_offset.norm() < 1e-9) {
      return false;
    }
    s.offset_returning = true;
    s.offset_from = ts.ee_offset;
    s.offset_t = 0.0;
    s.offset_T = std::max(p.approach_min_time, 1.875 * ts.ee_offset.norm() / p.approach_speed);
  }
  s.offset_t += dt;
  double u = 0.0;
  double u_dot = 0.0;
  quinticScaling(s.offset_t, s.offset_T, u, u_dot);
  ts.ee_offset = (1.0 - u) * s.offset_from;
  v_d -= u_dot * s.offset_from;
  if (s.offset_t >= s.offset_T) {
    ts.ee_offset.setZero();
    s.offset_returning = false;
  }
  return true;
}

void executeStep(const ControllerParams& p, ControllerState& s, const core::RobotStatus& status,
                 double dt, ControllerOutput& out) {
  const core::KinematicModel& model = *s.model;
  TaskState& ts = s.tasks;
  core::Vector3 x_d;
  core::Vector3 v_d;
  const double t = s.t_exec;
  const bool running = referenceStep(s, dt, x_d, v_d);
  const bool returning = running && offsetReturnStep(p, s, dt, v_d);
  s.x_d = x_d;
  s.x_primitive = x_d;
  updateDesiredStack(p, ts.force_norm, ts);
  if (!running) ts.desired = kStackEe;  // approach: the primitive's task only
  computeEeTask(model, p, x_d, v_d, ts);
  computeIcTask(model, p, p.ic_deadband, dt, ts);
  const bool with_ns = running && s.exec_has_ns;
  if (with_ns) {
    computeNsTask(model, p, s.exec_ns, t, ts);
    out.ns_active = true;
  }
  solveStacks(with_ns, ts);
  blend(dt, ts);
  s.x_d = x_d + ts.ee_offset;
  if (!running) return;
  // Whose interaction it is: the body of the latest contact (kept while the contact fades out).
  if (ts.contact.in_contact && ts.contact.body >= 0) {
    ts.ee_interaction = isEndEffectorBody(s, ts.contact.body);
  }
  updateOffsets(p, s.exec_has_ns, ts.ee_interaction && !returning, dt, ts);
  if (ts.desired != kStackEe && ts.contact.in_contact && ts.contact.body >= 0) {
    double& first = s.first_touch[static_cast<size_t>(ts.contact.body)];
    if (first < 0.0) first = t;
    s.touch_time[static_cast<size_t>(ts.contact.body)] += dt;
  }
  record(p, s, status, t);
  s.t_exec += dt;
  if (s.t_exec > s.exec_ee.duration() + 0.5 * p.record_period) finishRun(p, s, status.utime);
}

void teachStep(const ControllerParams& p, ControllerState& s, const core::RobotStatus& status,
               double dt) {
  TaskState& ts = s.tasks;
  computeIcTask(*s.model, p, p.ic_deadband, dt, ts);
  computeOriTask(*s.model, p, ts);
  solveTeachStack(ts);
  ts.ttc.step(kStackIcEe, dt);
  ts.desired = kStackIcEe;
  if (s.recording) {
    record(p, s, status, s.rec_time);
    s.rec_time += dt;
  }
}

void waitStep(const ControllerParams& p, ControllerState& s, const core::RobotStatus& status,
              double dt) {
  teachStep(p, s, status, dt);
  // A touch of the end-effector link that ends (no contact for touch_release_time)
  // sets the grasp (release) position to where the end effector then is (paper Sec. V-A).
  const TaskState& ts = s.tasks;
  const bool ee_touch = ts.contact.in_contact && isEndEffectorBody(s, ts.contact.body) &&
                        ts.force_norm >= p.fi;
  if (ee_touch) {
    s.touching = true;
    s.untouched_time = 0.0;
    return;
  }
  if (!s.touching) return;
  // The touch ends when nothing touches the arm any more (not only below fi): a hand still
  // resting on the flange would otherwise be the first contact of the run it starts.
  if (ts.contact.in_contact || ts.force_norm >= p.fi - p.hysteresis) {
    s.untouched_time = 0.0;
    return;
  }
  s.untouched_time += dt;
  if (s.untouched_time < p.touch_release_time) return;
  s.touching = false;
  const core::Vector3 where = core::tipPose(*s.model, ts.data_msr).translation();
  if (s.mode == Mode::kWaitGrasp) {
    s.grasp = where;
    s.grasp_set = true;
    setGripper(s, true);
    enterExecuteStart(p, s);
  } else {
    // A release taught after a corrected run follows the refined primitive (finishRun).
    s.release = where;
    s.release_set = true;
    setGripper(s, false);
    enterIdle(s);
  }
}

void homeStep(const ControllerParams& p, ControllerState& s, double dt) {
  s.t_home += dt;
  double u = 0.0;
  double u_dot = 0.0;
  quinticScaling(s.t_home, s.home_T, u, u_dot);
  const core::JointVector target = s.home_from + u * (p.home - s.home_from);
  s.tasks.qdot = u_dot * (p.home - s.home_from) + p.k_hold * (target - s.q_cmd);
  s.tasks.ttc.step(kStackEe, dt);
  s.tasks.desired = kStackEe;
  if (s.t_home >= s.home_T) {
    s.q_hold = p.home;
    s.mode = Mode::kIdle;
  }
}

void impedanceStep(const ControllerParams& p, ControllerState& s, const core::RobotStatus& status,
                   double dt) {
  const core::KinematicModel& model = *s.model;
  TaskState& ts = s.tasks;
  core::Vector3 x_d;
  core::Vector3 v_d;
  const bool running = referenceStep(s, dt, x_d, v_d);
  s.x_d = x_d;
  s.x_primitive = x_d;
  if (running) s.t_exec += dt;
  // Cartesian impedance at the flange on the measured state (paper Fig. 6): F = S e - D e_dot,
  // S = k I, D = 2 d sqrt(k) I, M = S_r e_o - D_r w, tau = J^T [F; M] - d_q q_dot. D_r and d_q
  // act on the light wrist joints and are kept small (params.hpp: explicit damping stability).
  const Eigen::Isometry3d X_WT = core::tipPose(model, ts.data_msr);
  core::tipJacobian(model, ts.data_msr, ts.J6);
  const core::Vector6 twist = ts.J6 * status.qd;
  const double k = p.impedance_stiffness;
  const double d = 2.0 * p.impedance_damping_ratio * std::sqrt(k);
  const double kr = p.impedance_rot_stiffness;
  const double dr = p.impedance_rot_damping;
  ts.ori_error = rotationError(ts.R_d, X_WT.linear());
  core::Vector6 wrench;
  wrench.head<3>() = k * (x_d - X_WT.translation()) + d * (v_d - twist.head<3>());
  wrench.tail<3>() = kr * ts.ori_error - dr * twist.tail<3>();
  s.tau_cmd = ts.J6.transpose() * wrench - p.impedance_joint_damping * status.qd;
  const core::JointVector effort = model.effortLimits();
  for (int j = 0; j < s.n; ++j) {
    if (std::abs(s.tau_cmd(j)) > effort(j)) {
      s.tau_cmd(j) = std::copysign(effort(j), s.tau_cmd(j));
      s.limited = true;
    }
    if (!std::isfinite(s.tau_cmd(j))) s.tau_cmd(j) = 0.0;
  }
  // The position command follows the measured arm, so a STOP holds where the arm is.
  s.q_cmd = status.q;
  ts.qdot.setZero(s.n);
  ts.qdot_prev.setZero(s.n);
  ts.ttc.step(kStackEe, dt);
  ts.desired = kStackEe;
  // The run ends like a TTC execution's; the arm is then held by position where it is (the
  // comparison mode records nothing and never waits for a release touch).
  if (running && s.t_exec > s.exec_ee.duration() + 0.5 * p.record_period) {
    s.phase = Phase::kNone;
    enterIdle(s);
  }
}

void fillOutput(const ControllerState& s, ControllerOutput& out) {
  const core::KinematicModel& model = *s.model;
  const TaskState& ts = s.tasks;
  out.mode = s.mode;
  out.weights = ts.ttc.weights();
  out.desired_stack = ts.desired;
  out.contact = ts.contact;
  out.force_norm = ts.force_norm;
  out.ee_desired = s.x_d;
  out.ee_measured = core::tipPose(model, ts.data_msr).translation();
  out.ee_commanded = core::tipPose(model, ts.data_cmd).translation();
  out.ee_error = (out.ee_desired - out.ee_measured).norm();
  out.ee_primitive = s.x_primitive;
  out.ee_primitive_error = (out.ee_primitive - out.ee_measured).norm();
  out.ori_error = ts.ori_error;
  out.ns_body = out.ns_active ? s.exec_ns.body : -1;
  if (out.ns_active) {
    out.ns_desired = ts.ns_d + ts.ns_offset;
    out.ns_measured = core::pointPosition(ts.data_msr, s.exec_ns.body, s.exec_ns.p_BP);
    out.ns_error = (out.ns_desired - out.ns_measured).norm();
  } else {
    out.ns_error = 0.0;
  }
  out.execution_time = (s.phase == Phase::kRun) ? s.t_exec : 0.0;
  out.qdot = ts.qdot;
  for (int i = 0; i < kNumStacks; ++i) out.stack_qdot[i] = ts.solver[i].qdot();
  out.limited = s.limited;
  out.demonstrations_ready = s.pending != PendingKind::kNone;
  out.gripper_closed = s.gripper_closed;
  out.gripper_changes = s.gripper_changes;
}

// The driver's set-point against the command it answers (the previous one): a driver that holds
// (stale commands, a start guard, a fallback to monitor mode, kitt-fri's not_engaged) keeps its
// set-point while the command moves on. After setpoint_hold_time away, stop what runs (mode
// HELD) and restart from the measured position, as at start-up; while it stays away the command
// follows the measured arm, so a driver that waits for commands near its held position takes
// them again. Not in impedance mode (no position command). RT-safe: yes.
void holdRecovery(const ControllerParams& p, ControllerState& s, const core::RobotStatus& status,
                  double dt) {
  if (p.setpoint_tolerance <= 0.0 || s.mode == Mode::kImpedance) {
    s.setpoint_away = false;
    s.setpoint_away_time = 0.0;
    return;
  }
  s.setpoint_distance = (status.q_cmd - s.q_cmd).cwiseAbs().maxCoeff();
  s.setpoint_away = s.setpoint_distance > p.setpoint_tolerance;
  s.setpoint_away_time = s.setpoint_away ? s.setpoint_away_time + dt : 0.0;
  const bool enter = s.setpoint_away && s.mode != Mode::kHeld &&
                     s.setpoint_away_time >= p.setpoint_hold_time;
  if (enter) ++s.counters.driver_holds;
  if (enter || (s.mode == Mode::kHeld && s.setpoint_away)) {
    s.recording = false;
    s.q_cmd = status.q;
    s.tasks.qdot.setZero(s.n);
    s.tasks.qdot_prev.setZero(s.n);
    enterIdle(s);
    s.mode = Mode::kHeld;
  }
}

// A status that failed validation: hold the last command.
StepStatus holdStep(ControllerState& s, int64_t utime, ControllerOutput& out) {
  ++s.counters.rejected_inputs;
  if (!s.initialized) return StepStatus::kUninitialized;
  if (++s.consecutive_bad >= kFaultAfterBadInputs && s.mode != Mode::kFault) {
    // Persistent bad input: stop what runs and hold (FAULT until the next command).
    s.phase = Phase::kNone;
    s.recording = false;
    s.mode = Mode::kFault;
    s.q_hold = s.q_cmd;
  }
  s.tasks.qdot.setZero(s.n);
  s.tasks.qdot_prev.setZero(s.n);
  out.command.utime = utime;
  if (s.mode == Mode::kImpedance) {
    // Torque mode: no position to hold; zero additional torque (gravity compensation only) is
    // the robot's own safe behaviour for one cycle.
    out.command.has_position = false;
    out.command.has_torque = true;
    out.command.tau.setZero(s.n);
  } else {
    out.command.has_position = true;
    out.command.has_torque = false;
    out.command.q = s.q_cmd;
  }
  fillOutput(s, out);
  return StepStatus::kHeld;
}

void modeStep(const ControllerParams& p, ControllerState& s, const core::RobotStatus& status,
              double dt, ControllerOutput& out) {
  TaskState& ts = s.tasks;
  switch (s.mode) {
    case Mode::kIdle:
    case Mode::kFault:
    case Mode::kHeld:
      holdVelocity(p, s);
      ts.ttc.step(kStackEe, dt);
      ts.desired = kStackEe;
      break;
    case Mode::kExecute:
      executeStep(p, s, status, dt, out);
      break;
    case Mode::kTeach:
      teachStep(p, s, status, dt);
      break;
    case Mode::kWaitGrasp:
    case Mode::kWaitRelease:
      waitStep(p, s, status, dt);
      break;
    case Mode::kHome:
      homeStep(p, s, dt);
      break;
    case Mode::kImpedance:
      impedanceStep(p, s, status, dt);
      break;
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Step

StepStatus step(const ControllerParams& p, const ControllerInput& input, ControllerState& s,
                ControllerOutput& out) {
  if (input.status == nullptr) return holdStep(s, input.utime, out);
  const core::RobotStatus& status = *input.status;
  KITT_DEMAND(status.numJoints() == s.n);
  TaskState& ts = s.tasks;
  ++s.counters.steps;
  s.consecutive_bad = 0;
  double dt = 0.0;
  if (!s.initialized) {
    s.q_cmd = status.q;
    s.q_hold = status.q;
    ts.qdot.setZero(s.n);
    ts.qdot_prev.setZero(s.n);
    s.initialized = true;
  } else if (status.utime > s.last_utime) {
    dt = std::min(static_cast<double>(status.utime - s.last_utime) * 1e-6, p.max_dt);
  }
  s.last_utime = status.utime;
  s.q_msr = status.q;
  holdRecovery(p, s, status, dt);

  updateKinematics(*s.model, p, s.q_cmd, status, ts);
  s.x_d = core::tipPose(*s.model, ts.data_cmd).translation();
  s.x_primitive = s.x_d;
  ts.ori_error.setZero();
  out.ns_active = false;
  s.limited = false;

  if (ts.tare.active) {
    // Tare before teaching or an execution: hold still while the window at rest fills. A
    // recording asked for meanwhile (RECORD_START right after TEACH) records the held arm.
    tareStep(p, status, dt, ts);
    holdVelocity(p, s);
    ts.ttc.step(kStackEe, dt);
    ts.desired = kStackEe;
    if (s.mode == Mode::kTeach && s.recording) {
      record(p, s, status, s.rec_time);
      s.rec_time += dt;
    }
  } else {
    modeStep(p, s, status, dt, out);
  }

  out.command.utime = status.utime;
  // Hand guiding on a joint-impedance arm: the arm is compliant by its stiffness, not by the
  // admittance, and the set-point follows the measured arm, so that the stiffness can rise
  // again without a pull (drivers/fri/README.md, "Joint impedance").
  const bool hand_guided = p.joint_impedance && !ts.tare.active &&
                           (s.mode == Mode::kTeach || s.mode == Mode::kWaitGrasp ||
                            s.mode == Mode::kWaitRelease);
  if (hand_guided) {
    s.q_cmd = status.q;
    ts.qdot.setZero(s.n);
  }
  out.impedance = p.joint_impedance;
  out.impedance_torque.setZero(s.n);
  if (hand_guided) {
    out.stiffness = p.teach_stiffness;
    out.damping = p.teach_damping;
  } else if (s.mode == Mode::kImpedance) {
    // Fig. 6 through joint impedance: zero stiffness, the Cartesian law's torques added.
    out.stiffness = 0.0;
    out.damping = 0.0;
    out.impedance_torque = s.tau_cmd;
  } else {
    out.stiffness = p.execute_stiffness;
    out.damping = p.execute_damping;
  }
  if (s.mode == Mode::kImpedance && p.joint_impedance) {
    // kitt-fri takes the torques on LWR_IMPEDANCE_COMMAND and the set-point here: the
    // measured arm (executeImpedance keeps q_cmd on it).
    out.command.has_position = true;
    out.command.has_torque = false;
    out.command.q = s.q_cmd;
  } else if (s.mode == Mode::kImpedance) {
    out.command.has_position = false;
    out.command.has_torque = true;
    out.command.tau = s.tau_cmd;
    out.command.q = s.q_cmd;
  } else {
    if (applyLimits(p, s.q_cmd, dt, ts)) s.limited = true;
    if (dt > 0.0) s.q_cmd += ts.qdot * dt;
    out.command.has_position = true;
    out.command.has_torque = false;
    out.command.q = s.q_cmd;
    out.command.tau.setZero(s.n);
  }
  if (s.limited) ++s.counters.limited_steps;
  fillOutput(s, out);
  return s.limited ? StepStatus::kLimited : StepStatus::kOk;
}

}  // namespace kitt::controller
