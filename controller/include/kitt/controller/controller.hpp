#pragma once
/// @file
/// The kitt controller without I/O: one step per LWR_STATUS computes the next joint command.
///
/// Tasks (velocity level, x_dot = J(q) q_dot, world frame):
/// - T_ee: the flange (tip link origin), 6-D: position from the primitive, orientation fixed at
///   the start of the execution; x_dot = [x_dot_d + k_ee e_p; k_ori e_o], e_o the axis-angle of
///   R_d R^T.
/// - T_ic: the contact point (end of the contact link), 3-D: x_dot_ic = c f_e (Eq. 6).
/// - T_ns: a point of a link following a learned null-space primitive, x_dot_d + k_ns e.
/// - T_ori: orientation hold (teach and wait modes), 3-D.
/// - hold: joint space, q_dot = k_hold (q_hold - q) (idle, fault, after an execution).
///
/// Stacks blended by TTC (ttc.hpp), one IK each (prioritized_ik.hpp):
///   0: [T_ee] or [T_ee, T_ns] when a null-space primitive runs,  1: [T_ee, T_ic],
///   2: [T_ic, T_ee]. Stacks 0 and 1 share their first level, which is solved once.
/// Desired stack by Table I on f = |f_e|: f < fi -> 0, fi <= f < fs -> 1, f >= fs -> 2, with a
/// hysteresis band h: a threshold is crossed upwards at fi (fs) and downwards at fi - h
/// (fs - h). No dwell: the weight filter already makes every switch last (s + 4) / p seconds or
/// more, and a reversal in the middle of a transition is smooth (w stays C^s).
///
/// Corrections shift the references: while [T_ic, T_ee] leads, the end-effector reference follows
/// the arm (o' = -w_2 k_ee e), so the rest of the primitive runs shifted by the human's correction
/// instead of snapping back when the human lets go; the null-space reference follows likewise
/// while a stack without T_ns leads. TTC_STATUS reports the shifted reference.
///
/// Kinematics are evaluated at the commanded configuration q_cmd (the controller integrates its
/// own command, q_cmd += q_dot dt, as a kinematic controller on a stiff position-controlled arm);
/// the measured configuration is used for the force estimate's Jacobian, for recording and for
/// the reported measured poses. q_cmd starts at the first measured configuration.
///
/// Limits, in this order on q_dot: uniform scaling to velocity_scale x the URDF velocity limits
/// (keeps the direction, so the TTC bound still holds), per-joint acceleration bound
/// max_acceleration (only binds on mode changes and faults), and q_cmd clamped within
/// position_margin of the position limits. Each limited step is counted.
///
/// RT-safe: step() and holdStep() do not allocate, lock, print or throw. applyCommand(),
/// setPrimitive() and takeDemonstrations() are not RT-safe (they may allocate) and are called
/// by the node between steps.

#include <cstdint>
#include <string>
#include <vector>

#include "kitt/controller/force_estimation.hpp"
#include "kitt/controller/params.hpp"
#include "kitt/controller/prioritized_ik.hpp"
#include "kitt/controller/reference.hpp"
#include "kitt/controller/ttc.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/core/robot_state.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"

namespace kitt::controller {

/// Controller mode (values = ttc_status_t MODE_*).
enum class Mode : int8_t {
  kIdle = 0,
  kTeach = 1,
  kWaitGrasp = 2,
  kWaitRelease = 3,
  kExecute = 4,
  kHome = 5,
  kImpedance = 6,
  kFault = 7,
};

/// Stack indices.
inline constexpr int kStackEe = 0;
inline constexpr int kStackEeIc = 1;
inline constexpr int kStackIcEe = 2;
inline constexpr int kNumStacks = 3;

/// Outcome of a step.
enum class StepStatus : uint8_t {
  kOk = 0,
  kLimited,        ///< a velocity, acceleration or position limit clamped the command
  kHeld,           ///< bad input: the last command is held
  kUninitialized,  ///< no valid status yet: nothing to command
};

/// Outcome of a TEACH_COMMAND.
enum class CommandResult : uint8_t {
  kOk = 0,
  kRejected,  ///< not possible now (e.g. EXECUTE without an "ee" primitive), counted
  kBadParam,  ///< SET_PARAMS with an unknown name or invalid value (nothing applied), counted
  kIgnored,   ///< a command for other receivers (FIT, RESET)
};

/// What a step produced: the command and the telemetry of TTC_STATUS.
struct StepOutput {
  core::JointCommand command;
  Mode mode = Mode::kIdle;
  WeightVector weights;
  int desired_stack = kStackEe;
  ContactEstimate contact;
  double force_norm = 0.0;
  core::Vector3 ee_desired = core::Vector3::Zero();
  core::Vector3 ee_measured = core::Vector3::Zero();
  core::Vector3 ee_commanded = core::Vector3::Zero();
  core::Vector3 ori_error = core::Vector3::Zero();
  double ee_error = 0.0;  ///< |ee_desired - ee_measured|, m
  bool ns_active = false;
  int ns_body = -1;
  core::Vector3 ns_desired = core::Vector3::Zero();
  core::Vector3 ns_measured = core::Vector3::Zero();
  double ns_error = 0.0;
  double execution_time = 0.0;  ///< s since the start of the running primitive (0 if none)
  core::JointVector qdot;       ///< the blended, limited joint velocity, rad/s
  /// Per-stack joint velocities before blending (rad/s), for tests and the smoothness study.
  core::JointVector stack_qdot[kNumStacks];
  bool limited = false;
  bool demonstrations_ready = false;  ///< takeDemonstrations() has something
};

/// Counters since start.
struct ControllerCounters {
  int64_t steps = 0;
  int64_t rejected_inputs = 0;   ///< bad statuses (held)
  int64_t rejected_commands = 0; ///< TEACH_COMMANDs rejected (incl. bad params)
  int64_t rejected_primitives = 0;
  int64_t limited_steps = 0;
};

class Controller {
 public:
  /// @throws core::ConfigError when @p params are invalid for the model.
  Controller(const core::KinematicModel& model, const ControllerParams& params);

  /// One control step for a valid status. RT-safe: yes.
  StepStatus step(const core::RobotStatus& status, StepOutput& out);

  /// A step for a status that failed validation: command the last commanded position (utime
  /// echoes @p utime), count it. Returns kUninitialized when no valid status came yet (nothing
  /// to command). RT-safe: yes.
  StepStatus holdStep(int64_t utime, StepOutput& out);

  /// Take an operator command (TEACH_COMMAND). Not RT-safe.
  CommandResult applyCommand(const kitt::teach_command_t& command);

  /// Store a primitive version (PRIMITIVE); used from the next execution on. Returns false (and
  /// counts) when it is malformed: dim != 3, fewer than 2 samples, sizes that disagree with the
  /// counts, non-finite values, sample_period <= 0, unknown link. Not RT-safe.
  bool setPrimitive(const kitt::primitive_t& primitive);

  /// Move the finished demonstrations into @p out (appends). Not RT-safe.
  void takeDemonstrations(std::vector<kitt::demonstration_t>& out);

  Mode mode() const { return mode_; }
  const ControllerParams& params() const { return params_; }
  const ControllerCounters& counters() const { return counters_; }
  int32_t lastCommandSequence() const { return last_sequence_; }
  const core::KinematicModel& model() const { return model_; }
  /// Names of the stacks as shown in TTC_STATUS.
  static const char* stackName(int stack);
  /// The primitive being executed ("ee"), or null.
  const PrimitiveTrajectory* executing() const;
  const PrimitiveTrajectory* executingNullSpace() const;
  bool graspSet() const { return grasp_set_; }
  bool releaseSet() const { return release_set_; }
  const core::Vector3& grasp() const { return grasp_; }
  const core::Vector3& release() const { return release_; }
  /// True for bodies whose end point moves rigidly with the flange (wrist centre and beyond on
  /// the LWR): contacts there count as end-effector contacts.
  bool isEndEffectorBody(int body) const;
  // The body was the contact link of this execution's interaction for min_correction_time.
  bool corrected(int body) const;
  /// Use a hard switch of stacks instead of TTC (for the smoothness comparison only).
  void setHardSwitch(bool on) { hard_switch_ = on; }

 private:
  enum class Phase : uint8_t { kNone, kApproach, kRun };
  enum class PendingKind : uint8_t { kNone, kBatch, kRefinement };

  void enterIdle();
  void enterExecuteStart();
  void startRun();
  void finishRun(int64_t utime);
  void updateDesiredStack(double f);
  void computeEeTask(const core::Vector3& x_d, const core::Vector3& v_d);
  void computeOriTask();
  void computeIcTask(double deadband, double dt);
  void computeNsTask(double t);
  void solveStacks(bool with_ns);
  void updateOffsets(double dt);
  void blend(double dt);
  bool referenceStep(double dt, core::Vector3& x, core::Vector3& v);
  void executeStep(const core::RobotStatus& status, double dt, StepOutput& out);
  void teachStep(const core::RobotStatus& status, double dt);
  void waitStep(const core::RobotStatus& status, double dt);
  void homeStep(double dt);
  void impedanceStep(const core::RobotStatus& status, double dt, StepOutput& out);
  void holdVelocity();
  bool applyLimits(double dt);
  void record(const core::JointVector& q, double t);
  void trajectoryAt(double t, core::Vector3& x, core::Vector3& v) const;
  void fillOutput(StepOutput& out) const;

  const core::KinematicModel& model_;
  ControllerParams params_;
  int n_;
  core::KinematicData data_cmd_;
  core::KinematicData data_msr_;
  ForceEstimator estimator_;
  TaskTransition ttc_;
  StackSolver solver_[kNumStacks];
  core::JointVector vel_limit_;
  core::JointVector lower_;
  core::JointVector upper_;

  // State.
  Mode mode_ = Mode::kIdle;
  Phase phase_ = Phase::kNone;
  bool initialized_ = false;
  bool hard_switch_ = false;
  int64_t last_utime_ = -1;
  int consecutive_bad_ = 0;
  bool limited_ = false;
  int tip_body_ = 0;
  core::Vector3 p_BT_ = core::Vector3::Zero();  // flange point in the tip body's frame
  core::JointVector q_msr_;
  core::JointVector tau_cmd_;
  core::JointVector q_cmd_;
  core::JointVector qdot_;
  core::JointVector qdot_prev_;
  core::JointVector q_hold_;
  int desired_ = kStackEe;
  ContactEstimate contact_;
  double force_norm_ = 0.0;
  int ic_body_ = -1;
  core::Vector3 ic_p_BC_ = core::Vector3::Zero();
  core::Matrix3 R_d_ = core::Matrix3::Identity();
  core::Vector3 x_d_ = core::Vector3::Zero();
  core::Vector3 v_d_ = core::Vector3::Zero();
  core::Vector3 ori_error_ = core::Vector3::Zero();
  core::Vector3 ns_d_ = core::Vector3::Zero();
  core::Vector3 ns_x_ = core::Vector3::Zero();
  core::Vector3 ee_error_ = core::Vector3::Zero();
  core::Vector3 xdot_ic_ = core::Vector3::Zero();  // filtered interaction velocity, m/s
  core::Vector3 ee_offset_ = core::Vector3::Zero();  // reference shift from corrections, m
  core::Vector3 ns_offset_ = core::Vector3::Zero();

  // Task Jacobians and references (preallocated).
  core::Jacobian6 J6_;
  core::Jacobian3 J3_;
  TaskJacobian J_ee_, J_ic_, J_ns_, J_ori_;
  TaskVector x_ee_, x_ic_, x_ns_, x_ori_;

  // Execution.
  std::vector<PrimitiveTrajectory> library_;  // newest version per name
  PrimitiveTrajectory exec_ee_;
  PrimitiveTrajectory exec_ns_;
  bool exec_has_ns_ = false;
  bool exec_impedance_ = false;
  double t_exec_ = 0.0;
  double t_approach_ = 0.0;
  double approach_T_ = 0.0;
  core::Vector3 approach_from_ = core::Vector3::Zero();
  core::Vector3 start_offset_ = core::Vector3::Zero();
  core::Vector3 end_offset_ = core::Vector3::Zero();
  bool grasp_set_ = false;
  bool release_set_ = false;
  core::Vector3 grasp_ = core::Vector3::Zero();
  core::Vector3 release_ = core::Vector3::Zero();
  bool touching_ = false;
  double untouched_time_ = 0.0;
  // Home.
  core::JointVector home_from_;
  double t_home_ = 0.0;
  double home_T_ = 0.0;

  // Recording: measured configurations at record_period.
  std::vector<core::JointVector> rec_q_;
  size_t rec_count_ = 0;
  double rec_next_ = 0.0;
  double rec_time_ = 0.0;
  bool recording_ = false;      // teach-mode recording (batch)
  std::string rec_primitive_;   // batch: what is recorded
  std::vector<bool> ee_body_;
  std::vector<double> first_touch_;  // per body, s from the start (-1: not touched)
  std::vector<double> touch_time_;   // per body, s of interaction with it as the contact link
  int64_t pending_utime_ = 0;
  PendingKind pending_ = PendingKind::kNone;

  ControllerCounters counters_;
  int32_t last_sequence_ = 0;
};

}  // namespace kitt::controller
