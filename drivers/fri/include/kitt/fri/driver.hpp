#pragma once
/// @file
/// The driver logic of kitt-fri as pure functions: `step` turns one measurement datagram into
/// the answer to send, the status to publish and the updated state; `admitCommand` decides
/// whether an LCM command may be used. No sockets, clocks, LCM, allocation or exceptions here:
/// the node (fri_node.hpp) owns the I/O and passes host time in.
///
/// Time. Every decision (start guard, command age, settle and release windows, velocity
/// estimate) uses the robot's clock, reconstructed from the KRC timestamp and the sequence
/// counter. The KRC timestamp is float32 seconds: after ~2.3 h of KRC uptime its resolution is
/// coarser than 1 ms, so the robot time is predicted from the previous one plus the counted
/// cycles and only kept within one float ulp of the timestamp. The published utime is that robot
/// time mapped to host time: host - robot offset filtered exponentially (factor 0.99 per
/// sample, as Drake's iiwa driver does), forced strictly increasing.
///
/// KRL handshake (the convention of the Stanford FRI Library's FRIControl.src, simplified):
///   $FRI_FRM_INT[15] (remote -> KRC) desired strategy: 10 joint position.
///   $FRI_FRM_INT[16] (remote -> KRC) request: 0 none, 10 friStart (enter command mode),
///                    20 friStop (back to monitor mode), 30 friClose (end the KRL program).
///   $FRI_TO_INT[16]  (KRC -> remote) KRL status: 10 monitor mode, 20 friStart done, 30 closed.
///   $FRI_TO_INT[15]  (KRC -> remote) strategy active in the KRL program.
/// The request is level-triggered: it is repeated in every answer, so a lost datagram does not
/// lose it. The driver requests friStart once the quality has been at least min_start_quality
/// for quality_settle seconds in monitor mode, and keeps requesting it while in command mode.
///
/// Command safety (every rejection is counted in Counters and published on LWR_FRI_STATE):
/// - Outside command mode, or with not all seven drives powered, or with a drive error, the
///   answer mirrors the KRC's set-point, jntPos = cmdJntPos + cmdJntPosFriOffset, so the KRC
///   raises no interpolation error (friRemote, ICRA 2010 §V.D.1).
/// - Start guard: commands are ignored for start_guard seconds after the first status of a
///   session (a controller left running must not move the robot).
/// - A command is admitted only if its utime equals the utime of one of the last kEchoHistory
///   published statuses; it is used only while its age (robot time since that status) is at
///   most max(command_timeout, 2 cycles). Otherwise the driver holds.
/// - Engage check: after holding, a command is followed only if it is within engage_tolerance
///   of the held set-point (no lunge towards a far-away target after a stop or a fallback).
/// - Joint limits from the URDF shrunk by limit_margin; per-cycle step at most
///   velocity_scale * velocity limit * cycle, measured from the KRC's current set-point (so a
///   lost answer never adds up to a larger step on the robot).
/// - External torque: |estExtJntTrq_i| above ext_torque_limit_i trips a hold; it releases after
///   the torques stayed below half the limits for trip_release seconds (0 = latched until the
///   session ends), and the controller must then re-engage.
/// - Hold = the KRC's set-point cmdJntPos + cmdJntPosFriOffset, approached with the step limit.
///
/// - External torque is debounced over kTripCycles consecutive datagrams (one corrupted value
///   does not trip).
///
/// Datagrams: duplicates and older datagrams (reordered, within kReorderWindow) are answered
/// with the previous answer and not published. FRI has no checksum of its own, so a datagram
/// that decodes but is implausible within the session is treated the same way (and counted):
/// a changed sample time, a sequence jump outside [-kReorderWindow, kMaxSequenceGap] or one that
/// disagrees with the timestamp, a timestamp off the predicted robot time by more than 0.1 s,
/// a measured joint jump beyond twice the velocity limit, or, in command mode, a KRC set-point
/// more than two steps from the driver's last answer. kImplausibleRun implausible datagrams in a
/// row, a host-time silence longer than link_timeout, or a KRC timestamp that jumps back by
/// more than 1 s start a new session (KRC restart): clock map, velocity filter, start guard and
/// command admission start over.
///
/// Step base. In command mode the answer stays within one step of both the KRC's set-point
/// (mirror) and the driver's previous answer: if the previous answer was lost, the KRC still
/// sees at most one step, and a slightly corrupted set-point cannot push the answer further than
/// one step from what the driver sent before.

/// Joint impedance (KRL strategy 30, FRI control 3). The driver asks for the strategy in
/// $FRI_FRM_INT[15] (params.strategy at start; later the control_strategy of an admitted
/// impedance command) and requests friStart only when the KRL program reports it in
/// $FRI_TO_INT[15] and robot.control matches (10 <-> 1, 30 <-> 3). When the wanted strategy
/// differs in command mode it requests friStop: the strategy, and with it cmdFlags, changes in
/// monitor mode only (ICRA 2010 Sec. V-B; friRemote). cmdFlags follow robot.control, which the
/// KRC changes only in monitor mode: JNTPOS in 1, JNTPOS|JNTTRQ|JNTSTIFF|JNTDAMP in 3.
/// In strategy 30 every answer carries finite stiffness (Nm/rad), damping (normalised) and added
/// torque (Nm):
/// - outside command mode (or with drives off): the mirrored set-point with the hold impedance
///   (hold_stiffness, hold_damping, no added torque), so friStart starts stiff;
/// - following, with an admitted impedance command younger than the command age limit: its
///   values, clamped to [0, max_stiffness], [0, 1], [-max_torque, max_torque]; a joint measured
///   outside its limits shrunk by limit_margin gets at least hold_stiffness (the set-point is
///   clamped inside, so the spring pushes it back in: zero stiffness only where it is safe);
/// - otherwise (no fresh impedance command while following): the hold impedance;
/// - holding (any hold reason): the set-point moves, within the step limit, to the measured
///   position latched when the hold began, and the impedance goes to the hold impedance: an arm
///   in gravity compensation whose controller stops is caught where it is, never left limp.
/// Each value then changes by at most its rate limit times the cycle from the previous answer
/// (stiffness, damping, torque), so neither a command nor a hold steps the joint torque.
/// The node decodes LWR_IMPEDANCE_COMMAND into ImpedanceCommand; admitImpedance checks it like
/// a position command (finite, right size, strategy 10 or 30, start guard, echo of a status).

#include <array>
#include <cstdint>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/robot_state.hpp"
#include "kitt/core/types.hpp"
#include "kitt/fri/handshake.hpp"
#include "kitt/fri/protocol.hpp"

namespace kitt::fri {


inline constexpr int kEchoHistory = 128;       ///< published utimes a command may echo
inline constexpr int kReorderWindow = 32;      ///< older datagrams within this are "late"
inline constexpr int kMaxSequenceGap = 1000;   ///< larger forward jumps are implausible
inline constexpr int kImplausibleRun = 3;      ///< implausible datagrams in a row = new session
inline constexpr int kTripCycles = 2;          ///< datagrams above the torque limit to trip

/// Joint impedance limits and the hold impedance (strategy 30; see the file comment).
struct ImpedanceParams {
  double max_stiffness = 2000.0;       ///< Nm/rad, per joint, (0, 5000]
  double max_stiffness_rate = 20000.0;  ///< Nm/rad per s (1000 Nm/rad in 50 ms)
  double max_damping_rate = 10.0;      ///< 1/s, change of the normalised damping
  core::JointVector max_torque;        ///< Nm, |added torque| per joint
  double max_torque_rate = 200.0;      ///< Nm/s
  double hold_stiffness = 1000.0;      ///< Nm/rad, with no fresh command, >= kMinHoldStiffness
  double hold_damping = 0.7;           ///< normalised, [0, 1]
};

/// Hold stiffness may not be lower (Nm/rad): 10 Nm of an unmodelled load then sags 0.1 rad.
inline constexpr double kMinHoldStiffness = 100.0;

/// Driver parameters. Build with fromModel() and adjust; validate() before use.
struct DriverParams {
  core::JointVector lower;           ///< rad, URDF lower limits (size 7)
  core::JointVector upper;           ///< rad, URDF upper limits
  core::JointVector velocity_limit;  ///< rad/s, URDF velocity limits
  core::JointVector ext_torque_limit;  ///< Nm, |tau_ext| trip level per joint

  double limit_margin = 0.0174533;   ///< rad (1°) kept away from each position limit
  double velocity_scale = 0.5;       ///< fraction of the velocity limits per cycle, (0, 1]
  double start_guard = 0.5;          ///< s, commands ignored after a session's first status
  double command_timeout = 0.02;     ///< s, a command older than max(this, 2 cycles) holds
  double engage_tolerance = 0.05;    ///< rad, max distance of a command from the hold to follow
  double trip_release = 1.0;         ///< s below half the torque limits to release (0: latched)
  double ext_torque_sign = 1.0;      ///< +1 or -1: maps estExtJntTrq to tau_ext = J^T f
  Quality min_start_quality = Quality::kPerfect;  ///< quality needed to request friStart
  double quality_settle = 0.2;       ///< s at min_start_quality before requesting friStart
  bool auto_command = true;          ///< request command mode at all (false: monitor only)
  double velocity_cutoff = 40.0;     ///< Hz, low-pass cutoff of the velocity estimate
  double clock_filter = 0.99;        ///< exponential factor of the host - robot offset filter
  double link_timeout = 0.2;         ///< s of host time without datagrams = new session
  int32_t strategy = kKrlStrategyPosition;  ///< KRL strategy wanted at start: 10 or 30
  ImpedanceParams impedance;         ///< strategy 30's limits

  /// Limits from @p model (must have 7 joints); ext_torque_limit = ext_torque_fraction * effort,
  /// impedance.max_torque = torque_fraction * effort.
  /// @throws core::ConfigError when the model does not have 7 joints or a fraction is outside
  /// (0, 1] ([0, 1] for torque_fraction).
  static DriverParams fromModel(const core::KinematicModel& model,
                                double ext_torque_fraction = 0.4, double torque_fraction = 0.1);

  /// @throws core::ConfigError naming the field, value and allowed range.
  void validate() const;
};

/// Counters since start (monotonic); published on LWR_FRI_STATE.
struct Counters {
  int64_t datagrams_received = 0;   ///< UDP datagrams read (node)
  int64_t datagrams_rejected = 0;   ///< failed decodeMeasurement (node)
  int64_t datagrams_duplicate = 0;  ///< same sequence number again
  int64_t datagrams_late = 0;       ///< older sequence number (reordered or delayed)
  int64_t datagrams_lost = 0;       ///< sequence numbers skipped
  int64_t datagrams_implausible = 0;  ///< decodable but inconsistent with the session
  int64_t answers_sent = 0;         ///< command datagrams sent (node)
  int64_t send_errors = 0;          ///< sendto failures (node)
  int64_t resyncs = 0;              ///< new sessions after the first (KRC restart, silence)
  int64_t commands_received = 0;    ///< LWR_COMMAND messages seen
  int64_t commands_accepted = 0;    ///< admitted (valid, fresh, outside the guard)
  int64_t commands_rejected = 0;    ///< undecodable, wrong size, non-finite, wrong mode
  int64_t commands_stale = 0;       ///< utime not echoing a recent status, or aged in use
  int64_t commands_guarded = 0;     ///< ignored by the start guard
  int64_t commands_far = 0;         ///< not followed: too far from the hold (engage check)
  int64_t commands_clamped = 0;     ///< altered by the position limits
  int64_t commands_step_limited = 0;  ///< altered by the per-cycle step limit
  int64_t hold_events = 0;          ///< switches from following to holding in command mode
  int64_t ext_torque_trips = 0;     ///< external-torque limit exceeded
  int64_t impedance_received = 0;   ///< LWR_IMPEDANCE_COMMAND messages seen
  int64_t impedance_accepted = 0;   ///< admitted
  int64_t impedance_rejected = 0;   ///< undecodable, wrong size, non-finite, unknown strategy
  int64_t impedance_stale = 0;      ///< not echoing a recent status
  int64_t impedance_guarded = 0;    ///< ignored by the start guard
  int64_t impedance_clamped = 0;    ///< a value altered by its limit (once per command)
  int64_t impedance_rate_limited = 0;  ///< a value altered by its rate limit (once per command)
  int64_t strategy_changes = 0;     ///< changes of the wanted KRL strategy
};

/// One LWR_IMPEDANCE_COMMAND, decoded (SI; vectors of size 7).
struct ImpedanceCommand {
  int64_t utime = 0;                 ///< echo of the status it answers, µs
  int32_t strategy = kKrlStrategyJointImpedance;  ///< KRL strategy wanted: 10 or 30
  core::JointVector stiffness;       ///< Nm/rad
  core::JointVector damping;         ///< normalised
  core::JointVector torque;          ///< Nm, added joint torque

  ImpedanceCommand();
};

/// Why the driver is not following the controller.
enum class HoldReason : uint8_t {
  kNone = 0,          ///< following the controller
  kNotCommandMode,    ///< FRI state is not CMD (mirroring)
  kDrivesOff,         ///< command mode, but drives unpowered or in error (mirroring)
  kNoCommand,         ///< no admitted command yet, or it went stale
  kNotEngaged,        ///< commands too far from the hold position
  kExtTorqueTrip,     ///< external torque limit exceeded
};
const char* toString(HoldReason reason);

/// Outcome of one step.
enum class StepStatus : uint8_t {
  kAnswered = 0,  ///< new datagram: answer and publish
  kRepeated,      ///< duplicate/late datagram: answer with the previous answer, do not publish
};

/// State carried between steps (plain data, copyable; no allocation).
struct DriverState {
  bool session_active = false;
  uint16_t last_seq = 0;
  float last_timestamp = 0.0f;
  int64_t last_host_us = 0;
  float msr_period = 0.0f;           ///< s, the session's desiredMsrSampleTime
  float cmd_period = 0.0f;           ///< s, the session's desiredCmdSampleTime
  int implausible_run = 0;
  int trip_run = 0;
  double robot_time = 0.0;           ///< s, reconstructed robot clock
  double session_start_time = 0.0;   ///< s, robot time of the session's first status
  double clock_offset = 0.0;         ///< s, filtered host - robot offset
  int64_t last_utime = -1;           ///< µs, last published utime

  std::array<int64_t, kEchoHistory> echo_utime{};  ///< ring of published utimes
  std::array<double, kEchoHistory> echo_time{};    ///< their robot times
  int echo_head = 0;
  int echo_count = 0;

  core::JointVector q_prev;
  core::JointVector qd;

  core::JointCommand command;        ///< last admitted command
  bool command_valid = false;
  double command_time = 0.0;         ///< robot time of the status the command answers
  int64_t command_id = 0;            ///< increments per admitted command
  int64_t command_id_far = -1;       ///< last command id counted as far
  int64_t command_id_clamped = -1;
  int64_t command_id_step = -1;

  bool commanding = false;           ///< CMD, drives on, no error (last step)
  bool following = false;            ///< commanded positions come from the controller
  HoldReason hold_reason = HoldReason::kNotCommandMode;
  bool tripped = false;
  bool below_release = false;
  double below_since = 0.0;

  bool quality_ok = false;
  double quality_ok_since = 0.0;
  int32_t krl_request = kRequestNone;
  bool shutdown_requested = false;
  /// Command mode is not to be asked for (the node's external-torque sign check has not passed,
  /// sign_check.hpp): no friStart in monitor mode, friStop in command mode.
  bool start_blocked = false;

  core::JointVector last_sent;       ///< rad, jntPos of the last answer
  core::JointVector last_sent_torque;  ///< Nm, addJntTrq of the last answer
  core::JointVector last_sent_stiffness;  ///< Nm/rad, jntStiffness of the last answer
  core::JointVector last_sent_damping;    ///< jntDamping of the last answer

  int32_t desired_strategy = 0;      ///< KRL strategy wanted (0: params.strategy not read yet)
  ImpedanceCommand impedance;        ///< last admitted impedance command
  bool impedance_valid = false;
  double impedance_time = 0.0;       ///< robot time of the status it answers
  int64_t impedance_id = 0;          ///< increments per admitted impedance command
  int64_t impedance_id_clamped = -1;
  int64_t impedance_id_rate = -1;
  bool hold_latched = false;         ///< strategy 30: hold_position is the hold's set-point
  core::JointVector hold_position;   ///< rad, measured position when the hold began
  CmdData last_answer{};             ///< the last answer (header unstamped), for repeats

  Counters counters;

  DriverState();
};

/// One measurement datagram, already validated by decodeMeasurement.
struct DriverInput {
  int64_t host_time_us = 0;   ///< host clock at reception, µs
  const MsrData* msr = nullptr;
};

/// What to send and publish.
struct DriverOutput {
  CmdData answer{};              ///< the command datagram; the node stamps the header
  core::RobotStatus status;      ///< LWR_STATUS content (valid when status == kAnswered)
  State fri_state = State::kOff;
  Quality quality = Quality::kUnacceptable;
  double cycle = 0.001;          ///< s, desiredCmdSampleTime
  double max_step = 0.0;         ///< rad, largest per-cycle step allowed this cycle (min joint)
  HoldReason hold_reason = HoldReason::kNotCommandMode;
  bool holding = true;
  int32_t krl_strategy = 0;      ///< strategy the KRL program reports ($FRI_TO_INT[15])
  int32_t desired_strategy = 0;  ///< strategy the answer asks for ($FRI_FRM_INT[15])
  double stiffness_min = 0.0;    ///< Nm/rad over the joints of the answer (0 in strategy 10)
  double stiffness_max = 0.0;
  double damping_max = 0.0;

  DriverOutput();
};

/// Process one validated measurement datagram. RT-safe: yes (no allocation, no throw).
StepStatus step(const DriverParams& params, const DriverInput& input, DriverState& state,
                DriverOutput& output);

/// Outcome of admitCommand.
enum class Admission : uint8_t { kAccepted = 0, kRejected, kGuarded, kStale };

/// Decide whether a decoded LCM command may be used (see the file comment); @p decode is the
/// result of codec::decodeCommand for @p command. Counts the outcome. RT-safe: yes.
Admission admitCommand(const DriverParams& params, core::DecodeStatus decode,
                       const core::JointCommand& command, DriverState& state);

/// Decide whether a decoded LWR_IMPEDANCE_COMMAND may be used; @p decode_ok is false when the
/// message did not decode or had the wrong joint count. Non-finite values and a strategy other
/// than 10 or 30 are rejected; the values are clamped to their limits when used (step). An
/// admitted command's strategy becomes the wanted one. Counts the outcome. RT-safe: yes.
Admission admitImpedance(const DriverParams& params, bool decode_ok,
                         const ImpedanceCommand& command, DriverState& state);

/// Ask the KRL side to leave command mode (friStop) from the next answer on. RT-safe: yes.
void requestShutdown(DriverState& state);

/// Largest per-cycle step of joint @p j for cycle @p cycle (s), rad.
double maxStep(const DriverParams& params, int j, double cycle);

}  // namespace kitt::fri
