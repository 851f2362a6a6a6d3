#pragma once
/// @file
/// The simulated LWR and its driver, without any I/O: the ODE arm, the two FRI-like control
/// modes, the driver's safety rules, the momentum observer that estimates external torques, the
/// pushes of the simulated human (SIM_PUSH and scenario interactions) and the obstacles.
///
/// One call of Simulator::step is one 1 kHz cycle: it takes the command that answers the
/// current status (or none), advances the world by dt (plus the sensing block's jitter, if any)
/// and returns the next status. Time is the simulator's own (starts at utime 0, + the cycle's
/// length per step); nothing here reads a clock. The sensing block (sensing.hpp) decides how far
/// the published tau_ext, the physical arm and the simulated human are from the ideal ones.
///
/// Safety (in this order, for a command presented to step()):
///  1. rejected: wrong joint count for the mode (position mode needs positions, torque mode
///     needs torques) or a non-finite value; counted, ignored;
///  2. guarded: simulated time < start_guard; counted, ignored;
///  3. stale: its utime is in the future or older than stale_timeout; counted, ignored;
///  4. accepted: clamped to the position limits (counted as clamped) and, per cycle, to the
///     velocity limits (counted as step_limited) for positions; for torques so that gravity
///     compensation + torque stays within the effort limits (counted as clamped). Each counter
///     counts a command at most once.
/// The arm holds (stiff position servo) when no command was accepted within the last
/// stale_timeout: at the last applied position command (position mode) or at the position
/// measured when the hold began (torque mode); before the first accepted command it holds the
/// start pose. Each switch from commanded to holding counts a hold event.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "kitt/core/dynamics.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/core/robot_state.hpp"
#include "kitt/sim/arm_world.hpp"
#include "kitt/sim/ode_arm.hpp"
#include "kitt/sim/scenario.hpp"
#include "kitt/sim/sensing.hpp"

namespace kitt::sim {

/// FRI-like control mode of the simulated arm (chosen at start, like on the KUKA side).
enum class ControlMode {
  kPosition,  ///< joint position: commanded positions tracked by a stiff servo (effort limited)
  kTorque,    ///< joint impedance with zero stiffness: command torque + gravity compensation
};

/// "position" / "torque".
const char* toString(ControlMode mode);

/// The physics engine of the arm (sim/README.md compares them).
enum class Engine {
  kReduced,  ///< ReducedArm: kitt's dynamics in joint coordinates, rows solved exactly (default)
  kOde,      ///< OdeArm: ODE 0.16's dWorldStep (the reference)
};

/// "reduced" / "ode".
const char* toString(Engine engine);

/// Parameters of the simulator (validated by the constructor).
struct SimParams {
  ControlMode mode = ControlMode::kPosition;
  /// Step, s (one FRI cycle).
  double dt = 1e-3;
  /// Commands are ignored (and the start pose held) while simulated time < start_guard, s.
  double start_guard = 0.25;
  /// Hold when no command was accepted for longer than this, s; also the maximum command age.
  double stale_timeout = 0.01;
  /// Momentum observer gain K_O, 1/s (time constant 1/K_O).
  double observer_gain = 100.0;
  /// Cut-off of the first-order low pass on the finite-difference velocity published as
  /// joint_velocity_estimated, Hz (0 = unfiltered).
  double velocity_filter_hz = 200.0;
  /// Viscous joint damping in torque mode, Nm s/rad (0 = none); implicit (motor-row CFM), so
  /// any value is stable. It is part of the measured joint torque.
  double torque_mode_damping = 0.0;
  /// Radius of the capsules that approximate the links for obstacle distances, m.
  double link_radius = 0.06;
  /// The arm's physics engine.
  Engine engine = Engine::kReduced;
  /// Parameters of the arm's world (both engines: stops, gravity; ODE: its ERP and CFM).
  OdeArmParams ode;
};

/// A constant force on a point of a body for a duration (from SIM_PUSH or a test).
struct Push {
  int body = 0;                            ///< model body index, 1..n
  core::Vector3 p_BP = core::Vector3::Zero();  ///< point, body frame, m
  core::Vector3 f_W = core::Vector3::Zero();   ///< force on the robot, world frame, N
  double duration = 0.0;                   ///< s
};

/// Most pushes one step can take in, and most that can be active at once.
inline constexpr int kMaxPushes = 8;

/// What arrives for one step.
struct SimInput {
  /// A command answering the current status was received (the command is then checked).
  bool has_command = false;
  core::JointCommand command;
  /// Commands the caller could not decode or had to drop since the last step (counted as
  /// rejected / stale).
  int rejected = 0;
  int stale = 0;
  /// Lockstep: the commander did not answer within the timeout (counted as a miss).
  bool missed = false;
  /// New pushes starting with this step.
  int num_pushes = 0;
  std::array<Push, kMaxPushes> pushes{};
};

/// What happened to the command of a step.
enum class CommandOutcome : uint8_t {
  kNone,      ///< no command
  kAccepted,  ///< applied as sent
  kClamped,   ///< applied after clamping (position / effort limits or per-cycle step limit)
  kRejected,  ///< wrong size for the mode or non-finite
  kGuarded,   ///< inside the start-up guard
  kStale,     ///< utime too old or in the future
};

/// Counters since start (monotonic), as on LWR_FRI_STATE.
struct SafetyCounters {
  int64_t accepted = 0;
  int64_t rejected = 0;
  int64_t stale = 0;
  int64_t guarded = 0;
  int64_t clamped = 0;       ///< altered by the position limits (torques: the effort limits)
  int64_t step_limited = 0;  ///< altered by the per-cycle step limit (velocity limit x dt)
  int64_t hold_events = 0;
  int64_t misses = 0;
  int64_t pushes_dropped = 0;  ///< pushes beyond kMaxPushes active at once
  int64_t pushes_rejected = 0;  ///< pushes with bad fields (non-finite, duration <= 0)
};

/// The simulated gripper and the scenario's part (Part): ground truth for SIM_WORLD.
struct GripperOutput {
  bool closed = false;
  bool part_held = false;
  core::Vector3 part_W = core::Vector3::Zero();       ///< the part's position, world, m
  int parts_placed = 0;                               ///< parts put down so far
  core::Vector3 last_placed_W = core::Vector3::Zero();  ///< where the last one was put down, m
  int missed_grasps = 0;  ///< closings with the part out of reach (nothing grasped)
};

/// Result of one step: the status to publish and ground truth for tests and reports.
struct SimOutput {
  /// LWR_STATUS content at the new time (utime in µs).
  core::RobotStatus status;
  /// Ground truth: sum of J_c^T f_c over every force applied during the step (Nm).
  core::JointVector tau_ext_true;
  /// Joint velocities reported by ODE after the step, rad/s (ground truth).
  core::JointVector qd_true;
  /// Tip (flange) pose in the world frame.
  core::Isometry3 X_WT = core::Isometry3::Identity();
  /// External wrench at the tip estimated from tau_ext ([f; m], N and Nm, world frame, moment
  /// about the tip origin): damped least squares of J_T^T w = tau_ext.
  core::Vector6 wrench_tip_W = core::Vector6::Zero();
  CommandOutcome command = CommandOutcome::kNone;
  SafetyCounters counters;
  bool holding = true;
  /// The simulated human.
  HumanOutput human;
  /// The simulated gripper and its part.
  GripperOutput gripper;
  /// False when the ODE state turned non-finite (the world is then frozen: every later step
  /// repeats the last finite status).
  bool healthy = true;
};

/// The simulated arm + driver. Construction allocates; step() does not.
class Simulator {
 public:
  /// @param model chain to simulate (copied).
  /// @param q_start start pose (rad, size n, within limits).
  /// @param scenario human interactions and obstacles (validated against the model).
  /// @throws core::ConfigError on bad parameters (field, value, limit named). RT-safe: no.
  Simulator(const core::KinematicModel& model, const core::JointVector& q_start,
            const SimParams& params = {}, const Scenario& scenario = {});
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// One cycle. RT-safe: yes (no allocation, no locks, no I/O, never throws).
  const SimOutput& step(const SimInput& in);

  /// The latest output (the initial status, utime 0, before the first step).
  const SimOutput& output() const { return out_; }
  /// Current simulated time, µs.
  int64_t utime() const { return out_.status.utime; }

  /// The model everyone believes in (the URDF): the observer's, the controller's.
  const core::KinematicModel& model() const { return model_; }
  /// The arm the physics simulates (model() with the sensing block's payload and inertia
  /// errors; equal to it under ideal sensing).
  const core::KinematicModel& physicalArm() const { return arm_model_; }
  /// The sensing errors' random source (its bias, for tests).
  const SensingNoise& sensingNoise() const { return noise_; }
  const SimParams& params() const { return params_; }
  const Scenario& scenario() const { return scenario_; }
  int numJoints() const { return model_.numJoints(); }

  /// Push from a link name and a point in that link's frame (m); converts to a body Push.
  /// @return false (and counts the push as rejected) when the link is not on the chain.
  bool makePush(const std::string& link, const core::Vector3& p_LP, const core::Vector3& f_W,
                double duration, Push& out) const;

  /// The gripper closes (@p closed) or opens now (GRIPPER_COMMAND). Closing with the flange
  /// origin within the part's radius grasps the part (it then keeps its pose relative to the
  /// flange); opening puts a held part down where it is, and the feeder lays the next one at
  /// the scenario's position. No change when the state is already @p closed. RT-safe: yes.
  void setGripper(bool closed);

  /// A cue for the simulated human (SIM_CUE): arms the interactions waiting for @p name.
  /// @return how many interactions wait for it. RT-safe: yes.
  int cue(const std::string& name);

  /// Minimum distance (m) between the capsule of link body @p body (1..n) and obstacle @p o,
  /// for the current configuration; negative when they overlap.
  double linkObstacleDistance(int body, int obstacle) const;

 private:
  void processCommand(const SimInput& in);
  void actuate();
  void applyForces();
  void measure();

  core::KinematicModel model_;
  SimParams params_;
  Scenario scenario_;
  core::KinematicModel arm_model_;  // the physics' arm (before arm_, which refers to it)
  int n_ = 0;
  int64_t dt_us_ = 1000;
  double dt_ = 1e-3;  // this cycle's length, s (dt + jitter)
  SensingNoise noise_;
  std::unique_ptr<ArmWorld> arm_;
  core::DynamicsData obs_dyn_;  // dynamics of the current configuration (observer's model)
  core::MomentumObserverParams obs_params_;
  core::MomentumObserverState obs_;
  HumanModel human_;
  core::Vector3 p_TPart_ = core::Vector3::Zero();  // the held part in the flange frame, m
  // Per interaction: the point the hand grips (body frame; the force acts there) and what the
  // human perceived of the scenario's point (the one it steers) over the last reaction_delay: a
  // ring of positions and velocities, the oldest at seen_head_.
  std::vector<core::Vector3> grip_p_BP_;
  std::vector<std::vector<core::Vector3>> seen_p_;
  std::vector<std::vector<core::Vector3>> seen_v_;
  int seen_head_ = 0;

  // Command state.
  bool commanded_ = false;       // an accepted command is in force
  int64_t last_accept_us_ = 0;   // sim time of the last accepted command
  core::JointVector q_target_;   // position the servo tracks (position mode or hold)
  core::JointVector tau_cmd_;    // applied additional torque (torque mode)
  bool servo_cmd_ = false;       // torque mode: the last accepted command had positions only
  core::JointVector q_cmd_pub_;  // published joint_position_commanded
  core::JointVector q_start_;

  // Pushes in force.
  std::array<Push, kMaxPushes> pushes_{};
  std::array<double, kMaxPushes> push_left_{};
  int num_active_pushes_ = 0;

  // Scratch.
  ArmActuation act_;
  core::JointVector g_;
  core::JointVector qd_raw_;
  core::JointVector qd_filt_;
  core::JointVector q_prev_;
  core::JointVector tau_fb_;
  core::Jacobian6 J_;
  core::Jacobian3 Jv_;

  SimOutput out_;
};

}  // namespace kitt::sim
