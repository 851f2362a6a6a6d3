#pragma once
/// @file
/// The task and stack computation of one control step, apart from the command state machine
/// (controller.hpp): kinematics at the commanded and measured configurations, the force
/// estimate, the tasks T_ee, T_ic, T_ns and T_ori, the IK of every stack, the TTC blend and the
/// joint limits. Plain state (TaskState) and free functions; the mode logic decides which tasks
/// run and with which references.
///
/// Frames: world = robot base. Units: m, rad, s, N; task vectors in m/s (positions) and rad/s
/// (orientations). Kinematics are evaluated at the commanded configuration q_cmd (kinematic
/// controller on a stiff position-controlled arm); the measured configuration serves the force
/// estimate's Jacobian and the reported measured poses.
///
/// RT-safe: every function here (no allocation, lock, print or throw), once TaskState is built.

#include "kitt/controller/force_estimation.hpp"
#include "kitt/controller/params.hpp"
#include "kitt/controller/prioritized_ik.hpp"
#include "kitt/controller/reference.hpp"
#include "kitt/controller/ttc.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/core/robot_state.hpp"

namespace kitt::controller {

/// Stack indices (as in TTC_STATUS).
inline constexpr int kStackEe = 0;
inline constexpr int kStackEeIc = 1;
inline constexpr int kStackIcEe = 2;
inline constexpr int kNumStacks = 3;

/// The tare of the external torques (controller/README.md, "Tare"), preallocated.
struct Tare {
  bool active = false;    ///< the arm is held while the window at rest fills
  double window = 0.0;    ///< s at rest collected in the current window
  double waited = 0.0;    ///< s since this tare began
  int samples = 0;        ///< samples in the current window
  core::JointVector sum;     ///< sum of the raw tau_ext over the window, Nm
  core::JointVector sum_sq;  ///< sum of their squares, Nm^2
  core::JointVector bias;    ///< subtracted from LWR_STATUS tau_ext, Nm (0 before a tare)
  core::JointVector sigma;   ///< standard deviation of the last window, Nm (0 before a tare)
  int64_t count = 0;         ///< tares completed
  int64_t failures = 0;      ///< tares given up (no window at rest within tare_max_wait)
};

/// Everything the task and stack computation carries between steps, preallocated.
struct TaskState {
  /// @pre params validated for @p model (validate()). Allocates; not RT.
  TaskState(const core::KinematicModel& model, const ControllerParams& params);

  core::KinematicData data_cmd;  ///< forward kinematics at q_cmd
  core::KinematicData data_msr;  ///< forward kinematics at the measured q
  ForceEstimator estimator;
  TaskTransition ttc;
  StackSolver solver[kNumStacks];
  bool hard_switch = false;  ///< a hard switch of stacks instead of TTC (smoothness study only)

  Tare tare;
  core::JointVector tau_ext;     ///< LWR_STATUS tau_ext minus the tare's bias, Nm
  ForceEstimationParams force;   ///< params.force with the tare's thresholds (updateKinematics)
  ContactEstimate contact;
  double force_norm = 0.0;  ///< |f_e| when in contact, else 0, N
  int desired = kStackEe;   ///< desired stack by Table I

  int tip_body = 0;
  core::Vector3 p_BT = core::Vector3::Zero();  ///< flange point in the tip body's frame, m
  int ic_body = -1;                             ///< body of the interaction point
  core::Vector3 ic_p_BC = core::Vector3::Zero();  ///< interaction point in that body, m

  core::Matrix3 R_d = core::Matrix3::Identity();  ///< orientation held, world
  core::Vector3 ori_error = core::Vector3::Zero();  ///< axis-angle of R_d R^T, rad
  core::Vector3 ee_error = core::Vector3::Zero();   ///< flange position error, m
  core::Vector3 ns_d = core::Vector3::Zero();       ///< null-space reference (unshifted), m
  core::Vector3 ns_x = core::Vector3::Zero();       ///< null-space point at q_cmd, m
  core::Vector3 xdot_ic = core::Vector3::Zero();    ///< filtered interaction velocity, m/s
  core::Vector3 ee_offset = core::Vector3::Zero();  ///< reference shift from corrections, m
  /// The latest contact of this execution was on an end-effector body (the human holds the end
  /// effector): only then does ee_offset follow the end effector.
  bool ee_interaction = false;
  core::Vector3 ns_offset = core::Vector3::Zero();

  core::Jacobian6 J6;
  core::Jacobian3 J3;
  TaskJacobian J_ee, J_ic, J_ns, J_ori;
  TaskVector x_ee, x_ic, x_ns, x_ori;

  core::JointVector qdot;       ///< joint velocity of this step, rad/s
  core::JointVector qdot_prev;  ///< the previous step's limited velocity, rad/s
  core::JointVector vel_limit;  ///< velocity_scale x URDF limits, rad/s
  core::JointVector lower;      ///< position limits shrunk by position_margin, rad
  core::JointVector upper;
};

/// Forward kinematics at @p q_cmd and at the measured configuration, and the contact estimate
/// from the measured external torques less the tare's bias, each joint's threshold raised to
/// tare_sigmas x the tare's noise where that is higher; no contact while the tare runs.
/// RT-safe: yes.
void updateKinematics(const core::KinematicModel& model, const ControllerParams& params,
                      const core::JointVector& q_cmd, const core::RobotStatus& status,
                      TaskState& ts);

/// Begin a tare: the window restarts; the previous bias and thresholds stay until it completes.
/// RT-safe: yes.
void startTare(TaskState& ts);

/// One step of a running tare on the raw @p status tau_ext over @p dt s (a measured joint speed
/// above tare_rest_speed or an external torque above tare_max_bias restarts the window).
/// Returns true while the tare still runs.
/// RT-safe: yes.
bool tareStep(const ControllerParams& params, const core::RobotStatus& status, double dt,
              TaskState& ts);

/// Table I with a hysteresis band below each threshold on f = |f_e|, N. RT-safe: yes.
void updateDesiredStack(const ControllerParams& params, double f, TaskState& ts);

/// T_ee at the flange: x_dot = [v_d + k_ee e_p; k_ori e_o] with x_d shifted by ee_offset.
void computeEeTask(const core::KinematicModel& model, const ControllerParams& params,
                   const core::Vector3& x_d, const core::Vector3& v_d, TaskState& ts);

/// T_ori (orientation hold): x_dot = k_ori e_o.
void computeOriTask(const core::KinematicModel& model, const ControllerParams& params,
                    TaskState& ts);

/// T_ic at the contact point: x_dot_ic = c f_e (Eq. 6) with a dead band of @p deadband N and a
/// first-order lag over @p dt s.
void computeIcTask(const core::KinematicModel& model, const ControllerParams& params,
                   double deadband, double dt, TaskState& ts);

/// T_ns: the point of @p ns follows it at @p t s from its start, x_dot_d + k_ns e.
void computeNsTask(const core::KinematicModel& model, const ControllerParams& params,
                   const PrimitiveTrajectory& ns, double t, TaskState& ts);

/// The three stacks' IK: 0 = [T_ee] or [T_ee, T_ns], 1 = [T_ee, T_ic], 2 = [T_ic, T_ee].
void solveStacks(bool with_ns, TaskState& ts);

/// [T_ic, T_ori] alone (teach and wait modes) into stack 2's solver and qdot.
void solveTeachStack(TaskState& ts);

/// TTC step towards the desired stack and the blended qdot = sum_i w_i qdot_i (Sec. III).
void blend(double dt, TaskState& ts);

/// The reference shifts that follow the human's correction (Sec. V-A i), over @p dt s: the
/// end-effector reference only while @p ee_contact (the latest contact was on an end-effector
/// body).
void updateOffsets(const ControllerParams& params, bool with_ns, bool ee_contact, double dt,
                   TaskState& ts);

/// Velocity scaling, acceleration bound and position limits on ts.qdot for a step of @p dt s
/// from @p q_cmd. Returns true when a limit changed the velocity. RT-safe: yes.
bool applyLimits(const ControllerParams& params, const core::JointVector& q_cmd, double dt,
                 TaskState& ts);

/// Axis-angle of R_d R^T, rad.
core::Vector3 rotationError(const core::Matrix3& R_d, const core::Matrix3& R);

}  // namespace kitt::controller
