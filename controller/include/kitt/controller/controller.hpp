#pragma once
/// @file
/// The kitt controller without I/O: one step per LWR_STATUS computes the next joint command.
/// Shaped like the FRI driver (drivers/fri/driver.hpp): ControllerParams, ControllerInput,
/// ControllerState and ControllerOutput are plain structs and step() is a free function; the
/// clock is the status utime, never read inside the step. This file is the command state
/// machine (modes, TEACH_COMMAND, primitives, recording, demonstrations); the task and stack
/// computation it drives (kinematics, force estimate, tasks, IK of every stack, TTC, limits) is
/// in tasks.hpp. No LCM here: the node converts messages (controller_codec.hpp).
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
/// Tare (controller/README.md, "Tare"): TEACH and a TTC EXECUTE first hold the arm still for
/// tare_time while the mean and spread of tau_ext are measured; the mean is subtracted from
/// then on and the contact thresholds rise to tare_sigmas x the spread where that is higher.
///
/// Limits, in this order on q_dot: uniform scaling to velocity_scale x the URDF velocity limits
/// (keeps the direction, so the TTC bound still holds), per-joint acceleration bound
/// max_acceleration (only binds on mode changes and faults), and q_cmd clamped within
/// position_margin of the position limits. Each limited step is counted.
///
/// Demonstrations are built while recording: each recorded sample keeps, besides the measured
/// configuration, the world position of every point a demonstration can be made of (the flange,
/// the end of every link, the running null-space primitive's point), from the step's forward
/// kinematics of the measured configuration. At the end of a recording or of a corrected
/// execution the demonstrations are views into that buffer (pendingDemonstrations()), so no
/// forward kinematics over the recording runs on the 1 kHz path.
///
/// RT-safe: step(), pendingDemonstrations() and clearDemonstrations() do not allocate, lock,
/// print or throw. applyCommand(), installPrimitive() and takeDemonstrations() are not RT-safe
/// (they may allocate) and are called by the node between steps, on the same thread.

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kitt/controller/params.hpp"
#include "kitt/controller/reference.hpp"
#include "kitt/controller/tasks.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/core/robot_state.hpp"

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
  kHeld = 8,  ///< the driver's set-point stayed away from the command (holdRecovery in step())
};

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
  kBadParam,  ///< SET_PARAMS with an invalid value of a controller parameter (nothing applied),
              ///< counted
  kIgnored,   ///< a command for other receivers (FIT, RESET; SET_PARAMS naming no controller
              ///< parameter)
};

/// Operator command kinds (values = teach_command_t's constants; the codec checks them).
enum class CommandKind : int8_t {
  kTeach = 1,
  kRecordStart = 2,
  kRecordStop = 3,
  kExecute = 4,
  kStop = 5,
  kHome = 6,
  kSetParams = 7,
  kClearTargets = 8,
  kFit = 9,
  kReset = 10,
};

/// A TEACH_COMMAND as the controller takes it. `kind` may hold a value outside CommandKind (an
/// unknown command: rejected).
struct TeachCommand {
  CommandKind kind = CommandKind::kStop;
  int32_t sequence = 0;
  std::string primitive;  ///< "ee", a URDF link name, or empty
  std::vector<std::pair<std::string, double>> params;  ///< SET_PARAMS / EXECUTE options, SI
};

/// Demonstration kinds (values = demonstration_t KIND_*).
enum class DemonstrationKind : int8_t { kBatch = 0, kRefinement = 1 };

/// A finished recording: the trajectory of one point (world, m) at sample_period.
struct Demonstration {
  int64_t utime = 0;          ///< µs, robot clock: the end of the recording or execution
  std::string primitive;      ///< "ee" or the link name
  DemonstrationKind kind = DemonstrationKind::kBatch;
  int base_version = 0;       ///< version refined (0 for batch and new null-space primitives)
  core::Vector3 point_in_link = core::Vector3::Zero();  ///< the point in the link frame, m
  double correction_start = -1.0;  ///< s from the start of the first interaction, -1 for batch
  double sample_period = 0.01;     ///< s
  std::vector<core::Vector3> position;  ///< m, world
};

/// A finished demonstration as the controller holds it, without a copy: the samples stay in the
/// recording buffer (ControllerState::rec_points), valid until the next step.
struct DemonstrationView {
  int64_t utime = 0;           ///< µs, robot clock: the end of the recording or execution
  std::string_view primitive;  ///< "ee" or the link name (points into the state or the model)
  DemonstrationKind kind = DemonstrationKind::kBatch;
  int base_version = 0;
  core::Vector3 point_in_link = core::Vector3::Zero();  ///< m, link frame
  double correction_start = -1.0;  ///< s, -1 for batch
  double sample_period = 0.01;     ///< s
  const core::Vector3* position = nullptr;  ///< count samples, m, world
  size_t count = 0;
};

/// What a step produced: the command and the telemetry of TTC_STATUS.
struct ControllerOutput {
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
  /// The executed primitive's own reference x_d(t) (ee_desired without the correction offset;
  /// ee_desired in the other modes), m, and |ee_primitive - ee_measured|, m.
  core::Vector3 ee_primitive = core::Vector3::Zero();
  double ee_primitive_error = 0.0;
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
  bool demonstrations_ready = false;  ///< pendingDemonstrations() has something
  /// The gripper's wanted state (closed at the grasp, open at the release) and its changes
  /// since start (GRIPPER_COMMAND).
  bool gripper_closed = false;
  int gripper_changes = 0;
  /// Joint impedance (params.joint_impedance; LWR_IMPEDANCE_COMMAND): whether it is given, the
  /// stiffness (Nm/rad) and normalised damping of every joint, and the added torque (Nm:
  /// IMPEDANCE mode's torques, else 0).
  bool impedance = false;
  double stiffness = 0.0;
  double damping = 0.0;
  core::JointVector impedance_torque;
};

/// One step's input: the status (validated by codec::decodeStatus), or none when the status
/// failed validation (then the last command is held and @ref utime echoed).
struct ControllerInput {
  const core::RobotStatus* status = nullptr;  ///< @pre numJoints() == the model's, when set
  int64_t utime = 0;  ///< µs, robot clock; used when status is null (else status->utime)
};

/// Counters since start.
struct ControllerCounters {
  int64_t steps = 0;
  int64_t rejected_inputs = 0;   ///< bad statuses (held)
  int64_t rejected_commands = 0; ///< TEACH_COMMANDs rejected (incl. bad params)
  int64_t rejected_primitives = 0;
  int64_t limited_steps = 0;
  int64_t driver_holds = 0;      ///< times the driver's set-point stayed away (mode HELD)
};

/// Execution phase of a primitive.
enum class Phase : uint8_t { kNone, kApproach, kRun };
/// What pendingDemonstrations() reports.
enum class PendingKind : uint8_t { kNone, kBatch, kRefinement };

/// Everything carried between steps. Built once (allocates: the recording buffer, the library);
/// step() then never allocates.
struct ControllerState {
  /// @throws core::ConfigError when @p params are invalid for @p model. @p model must outlive
  /// the state.
  ControllerState(const core::KinematicModel& model, const ControllerParams& params);

  const core::KinematicModel* model;
  int n;
  TaskState tasks;  ///< kinematics, force estimate, tasks, stacks, TTC, limits
  std::vector<bool> ee_body;  ///< bodies whose end point moves rigidly with the flange

  Mode mode = Mode::kIdle;
  Phase phase = Phase::kNone;
  bool initialized = false;
  int64_t last_utime = -1;
  int consecutive_bad = 0;
  bool limited = false;
  core::JointVector q_msr;
  core::JointVector q_cmd;   ///< the integrated command, rad
  core::JointVector q_hold;  ///< joint-space hold target, rad
  core::JointVector tau_cmd;  ///< impedance mode torque, Nm
  core::Vector3 x_d = core::Vector3::Zero();  ///< the reported end-effector reference, m
  /// The primitive's own end-effector reference (x_d without the offset), m.
  core::Vector3 x_primitive = core::Vector3::Zero();

  // Execution.
  std::vector<PrimitiveTrajectory> library;  ///< newest version per name, in receipt order
  PrimitiveTrajectory exec_ee;
  PrimitiveTrajectory exec_ns;
  bool exec_has_ns = false;
  bool exec_impedance = false;
  double t_exec = 0.0;
  double t_approach = 0.0;
  double approach_T = 0.0;
  core::Vector3 approach_from = core::Vector3::Zero();
  core::Vector3 start_offset = core::Vector3::Zero();
  core::Vector3 end_offset = core::Vector3::Zero();
  bool grasp_set = false;
  bool release_set = false;
  core::Vector3 grasp = core::Vector3::Zero();
  core::Vector3 release = core::Vector3::Zero();
  bool touching = false;
  double untouched_time = 0.0;
  // The release was taught by a correction of the end effector (where the corrected run
  // ended): the refined primitive the learner makes of that run carries it, so executions end
  // where the primitive ends (no end offset) until a release is taught by touch again.
  bool release_follows = false;
  // The gripper's wanted state (GRIPPER_COMMAND) and its changes since start.
  bool gripper_closed = false;
  int gripper_changes = 0;
  // The end-effector reference's return to the primitive (ControllerParams::ee_offset_return):
  // time without contact in this run, s; returning, from which offset, for how long, s.
  double no_contact_time = 0.0;
  bool offset_returning = false;
  core::Vector3 offset_from = core::Vector3::Zero();
  double offset_t = 0.0;
  double offset_T = 0.0;
  // Home.
  core::JointVector home_from;
  double t_home = 0.0;
  double home_T = 0.0;

  // Recording: measured configurations at record_period, and per sample the world position
  // (m) of every point a demonstration can be made of, from the step's forward kinematics of
  // that configuration: rec_points[i * rec_q.size() + k] for sample k of point i, i = 0 the
  // flange (tasks.tip_body, tasks.p_BT), i = b in 1..numBodies-1 the end of body b, i =
  // numBodies the running null-space primitive's point (exec_ns). Preallocated for
  // max_record_time: (numBodies + 1) x 24 bytes per sample.
  std::vector<core::JointVector> rec_q;
  std::vector<core::Vector3> rec_points;
  size_t rec_count = 0;
  double rec_next = 0.0;
  double rec_time = 0.0;
  bool recording = false;     ///< teach-mode recording (batch)
  std::string rec_primitive;  ///< batch: what is recorded
  std::vector<double> first_touch;  ///< per body, s from the start (-1: not touched)
  std::vector<double> touch_time;   ///< per body, s of interaction with it as the contact link
  int64_t pending_utime = 0;
  PendingKind pending = PendingKind::kNone;

  ControllerCounters counters;
  int32_t last_sequence = 0;
  // The driver's set-point vs the command (LWR_STATUS joint_position_commanded): its distance
  // at the last step (rad, max over joints), whether it is beyond setpoint_tolerance, and for
  // how long it has been, s.
  double setpoint_distance = 0.0;
  bool setpoint_away = false;
  double setpoint_away_time = 0.0;
};

/// One control step. RT-safe: yes.
StepStatus step(const ControllerParams& params, const ControllerInput& input,
                ControllerState& state, ControllerOutput& output);

/// Take an operator command. SET_PARAMS sets the names that are controller parameters (all or
/// nothing among them) and leaves the other names to the other receivers (the learner's eta,
/// states, ...; kitt-teach reports a name no receiver took). When @p reason is not null it
/// receives why a command was refused, naming what was refused (the primitive or link, the
/// parameter with its value and limit, the mode that forbids the command), or what a taken
/// SET_PARAMS set. Not RT-safe.
CommandResult applyCommand(ControllerParams& params, ControllerState& state,
                           const TeachCommand& command, std::string* reason = nullptr);

/// The names among @p command's (SET_PARAMS) that are parameters of a controller with
/// @p params, in the command's order.
std::vector<std::string> ownParams(const ControllerParams& params, const TeachCommand& command);

/// Mode name as in TTC_STATUS ("IDLE", "TEACH", "WAIT_GRASP", ...).
const char* modeName(Mode mode);
/// Command name as in teach_command_t ("TEACH", "RECORD_START", ...; "unknown" otherwise).
const char* commandName(CommandKind kind);

/// Store a primitive version (already checked by the codec); used from the next execution on.
/// Returns false (and counts) when it is longer than max_record_time or empty. Not RT-safe.
bool installPrimitive(const ControllerParams& params, ControllerState& state,
                      PrimitiveTrajectory primitive);

/// The finished demonstrations, at most @p max of them, into @p out[0..): returns how many
/// (0 when none is pending). They stay pending until clearDemonstrations(). At most
/// maxDemonstrations() at a time. RT-safe: yes.
int pendingDemonstrations(const ControllerParams& params, const ControllerState& state,
                          DemonstrationView* out, int max);
/// The most demonstrations one recording or execution produces (the flange and every other
/// link): numBodies.
int maxDemonstrations(const ControllerState& state);
/// Drop the pending demonstrations. RT-safe: yes.
void clearDemonstrations(ControllerState& state);

/// Copy the finished demonstrations into @p out (appends) and clear them. Not RT-safe.
void takeDemonstrations(const ControllerParams& params, ControllerState& state,
                        std::vector<Demonstration>& out);

/// True for bodies whose end point moves rigidly with the flange (wrist centre and beyond on
/// the LWR): contacts there count as end-effector contacts.
bool isEndEffectorBody(const ControllerState& state, int body);
/// The body was the contact link of this execution's interaction for min_correction_time.
bool corrected(const ControllerParams& params, const ControllerState& state, int body);

/// Names of the stacks as shown in TTC_STATUS.
const char* stackName(int stack);

/// Owner of one controller's parameters and state, for the node, the tests and the benches.
class Controller {
 public:
  /// @throws core::ConfigError when @p params are invalid for the model.
  Controller(const core::KinematicModel& model, const ControllerParams& params)
      : params_(params), state_(model, params) {}

  /// One control step for a valid status. RT-safe: yes.
  StepStatus step(const core::RobotStatus& status, ControllerOutput& out) {
    return controller::step(params_, ControllerInput{&status, status.utime}, state_, out);
  }
  /// A step for a status that failed validation: command the last commanded position (utime
  /// echoes @p utime), count it. Returns kUninitialized when no valid status came yet (nothing
  /// to command). RT-safe: yes.
  StepStatus holdStep(int64_t utime, ControllerOutput& out) {
    return controller::step(params_, ControllerInput{nullptr, utime}, state_, out);
  }
  /// Not RT-safe.
  CommandResult applyCommand(const TeachCommand& command, std::string* reason = nullptr) {
    return controller::applyCommand(params_, state_, command, reason);
  }
  /// Not RT-safe.
  bool setPrimitive(PrimitiveTrajectory primitive) {
    return installPrimitive(params_, state_, std::move(primitive));
  }
  /// Count a primitive the codec refused.
  void rejectPrimitive() { ++state_.counters.rejected_primitives; }
  /// Count a command the codec refused.
  void rejectCommand() { ++state_.counters.rejected_commands; }
  /// Not RT-safe.
  void takeDemonstrations(std::vector<Demonstration>& out) {
    controller::takeDemonstrations(params_, state_, out);
  }
  /// RT-safe: yes (views into the state, valid until the next step).
  int pendingDemonstrations(DemonstrationView* out, int max) const {
    return controller::pendingDemonstrations(params_, state_, out, max);
  }
  int maxDemonstrations() const { return controller::maxDemonstrations(state_); }
  /// RT-safe: yes.
  void clearDemonstrations() { controller::clearDemonstrations(state_); }

  Mode mode() const { return state_.mode; }
  const ControllerParams& params() const { return params_; }
  const ControllerState& state() const { return state_; }
  const ControllerCounters& counters() const { return state_.counters; }
  int32_t lastCommandSequence() const { return state_.last_sequence; }
  const core::KinematicModel& model() const { return *state_.model; }
  static const char* stackName(int stack) { return controller::stackName(stack); }
  /// The primitive being executed ("ee"), or null.
  const PrimitiveTrajectory* executing() const;
  const PrimitiveTrajectory* executingNullSpace() const;
  bool graspSet() const { return state_.grasp_set; }
  bool releaseSet() const { return state_.release_set; }
  const core::Vector3& grasp() const { return state_.grasp; }
  const core::Vector3& release() const { return state_.release; }
  bool isEndEffectorBody(int body) const { return controller::isEndEffectorBody(state_, body); }
  bool corrected(int body) const { return controller::corrected(params_, state_, body); }
  /// Use a hard switch of stacks instead of TTC (for the smoothness comparison only).
  void setHardSwitch(bool on) { state_.tasks.hard_switch = on; }

 private:
  ControllerParams params_;
  ControllerState state_;
};

}  // namespace kitt::controller
