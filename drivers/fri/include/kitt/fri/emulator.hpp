#pragma once
/// @file
/// KrcEmulator: the robot side of FRI 1.x (a fake KRC2lr), so kitt-fri runs without a robot.
/// It sends measurement datagrams from one UDP socket to the remote, accepts answers on the same
/// socket, walks OFF -> MON -> CMD through a KRL script that speaks kitt-fri's handshake
/// (driver.hpp), computes quality from the answers it sees, applies commanded positions to a
/// Plant, checks every command like a KRC would (interpolation error on a too-large step or a
/// wrong set-point at friStart), and injects faults with a seeded generator.
///
/// Plant interface. The joint model is behind `Plant`: `step(dt, q_set)` advances it by one
/// cycle towards the KRC's joint set-point, `measure()` reports positions, torques, external
/// torques (tau_ext = J^T f, f applied to the robot), and optionally the tool pose, the
/// Jacobian and the external wrench. SimplePlant is a first-order joint model; kitt-sim can
/// implement Plant on its ODE world to offer `kitt-sim --fri HOST:PORT`.
///
/// Driving it. Either call tick() once per cycle and awaitAnswer() in between (lockstep, used by
/// the tests: a cycle ends when its answer arrived or the timeout passed), or run(), which
/// paces tick() by the wall clock and polls for answers until each next deadline.
///
/// Emulator decisions (not KUKA's; FRI does not publish them), documented here and in the
/// README:
/// - Quality over the last 100 datagrams (initially all counted as missed, so it ramps up):
///   PERFECT if >= 98 % answered on time, no miss in a row and (free-running) mean latency
///   <= cycle/2; OK if >= 90 %, at most 2 misses in a row and latency <= cycle; BAD if >= 70 %
///   and fewer than 5 misses in a row; otherwise UNACCEPTABLE, which in command mode falls back
///   to monitor mode. An answer is on time if it echoes the latest datagram before the next one.
/// - KRL script (polled every krl_poll seconds): OFF -> MON (friOpen) after open_delay;
///   friStart when $FRI_FRM_INT[16] = 10, the strategy in $FRI_FRM_INT[15] is 10 and the
///   quality is PERFECT; friStop on 20; friClose on 30.
/// - friStart fails with an interpolation error when the last answer's jntPos differs from the
///   set-point by more than start_tolerance. In command mode a step of a joint set-point above
///   krc_step_scale * velocity limit * cycle is an interpolation error too (-> MON, drives off).
/// - Drives power on drives_on_delay after friStart; in monitor mode they are on only with
///   drives_on_in_monitor. On leaving command mode the interpolator takes over the set-point
///   (cmdJntPos = set-point, offset 0), so the mirror rule stays consistent.
/// - A restart (KRC reboot) goes OFF for the given cycles, then friOpen again with the sequence
///   counter and the KRC clock starting from 0.
/// - Strategies 10 and 30 (joint impedance), as krl/kitt_fri.src: the KRL program reports its
///   strategy in $FRI_TO_INT[15] and robot.control (1 or 3); in monitor mode it switches to the
///   strategy asked for in $FRI_FRM_INT[15] (30 only when the plant supportsImpedance(); refused
///   and counted otherwise), one switch per poll; in command mode it never switches. friStart
///   needs the last answer's cmdFlags to be those of the strategy (JNTPOS; JNTPOS|JNTTRQ|
///   JNTSTIFF|JNTDAMP), else it is refused and counted. In command mode a change of cmdFlags, a
///   negative or non-finite stiffness, a damping outside [0, 1] or a non-finite torque is an
///   error (-> MON, drives off), like an interpolation error. In strategy 30 the plant gets the
///   answer's stiffness, damping and torque (stepImpedance); in monitor mode the KRC holds the
///   set-point with its own $STIFFNESS values (monitor_stiffness, monitor_damping).
///
/// Not RT-safe (it is a test tool); it does not allocate per cycle except in fault delays.

#include <array>
#include <atomic>
#include <cstdint>
#include <deque>
#include <random>
#include <string>
#include <vector>

#include "kitt/core/types.hpp"
#include "kitt/fri/protocol.hpp"
#include "kitt/fri/udp.hpp"

namespace kitt::fri {

using JointArray = std::array<double, kNumJoints>;

/// What a plant reports (SI, conventional orders).
struct PlantMeasurement {
  JointArray q{};        ///< rad, measured joint positions
  JointArray tau{};      ///< Nm, measured joint torques
  JointArray tau_ext{};  ///< Nm, external joint torques, tau_ext = J^T f (f on the robot)
  core::Vector6 wrench = core::Vector6::Zero();  ///< [Fx Fy Fz Tx Ty Tz] N, Nm (task frame)
  core::Isometry3 X_tcp = core::Isometry3::Identity();  ///< tool pose in the base frame
  core::Jacobian6 J = core::Jacobian6::Zero(6, kNumJoints);  ///< [v; w], task frame
};

/// The KRC's joint impedance parameters of one cycle (strategy 30), joint order A1..A7.
struct JointImpedance {
  JointArray stiffness{};  ///< Nm/rad
  JointArray damping{};    ///< normalised, 0..1
  JointArray torque{};     ///< Nm, added joint torque
};

/// The joint model the emulated KRC drives.
class Plant {
 public:
  virtual ~Plant() = default;
  /// Advance by @p dt seconds towards the joint set-point @p q_set (rad), position control.
  virtual void step(double dt, const JointArray& q_set) = 0;
  /// Whether stepImpedance is modelled (the emulator refuses strategy 30 otherwise).
  virtual bool supportsImpedance() const { return false; }
  /// Advance by @p dt seconds under the KRC's joint impedance law with gravity compensated:
  /// tau = k (q_set - q) - D qd + torque (ICRA 2010 Sec. V-D). Called only when
  /// supportsImpedance(); the default is a programmer error.
  virtual void stepImpedance(double dt, const JointArray& q_set, const JointImpedance& impedance);
  /// Report the current state.
  virtual void measure(PlantMeasurement& out) const = 0;
};

/// Position control: first-order joint model, q approaches the set-point with time constant
/// tau (0: at once); the external torques set by the user are only reported (a stiff servo).
/// Joint impedance: each joint a gravity-compensated rigid body, inertia I, viscous friction b,
///   I qdd = k (q_set - q) - 2 d sqrt(k I) qd - b qd + torque + tau_ext,
/// integrated semi-implicitly in 0.1 ms substeps: with k = 0 the joint moves freely under the
/// external torque (terminal velocity tau_ext / b). I and b are our choices, of the order of a
/// LWR joint's link inertia and joint friction, not KUKA data.
class SimplePlant : public Plant {
 public:
  explicit SimplePlant(const JointArray& q0, double time_constant = 0.005, double inertia = 0.5,
                       double friction = 5.0);
  void step(double dt, const JointArray& q_set) override;
  bool supportsImpedance() const override { return true; }
  void stepImpedance(double dt, const JointArray& q_set, const JointImpedance& impedance) override;
  void measure(PlantMeasurement& out) const override;
  void setExternalTorque(const JointArray& tau_ext) { tau_ext_ = tau_ext; }
  const JointArray& q() const { return q_; }
  const JointArray& qd() const { return qd_; }

 private:
  JointArray q_;
  JointArray qd_{};
  JointArray q_set_;
  JointArray tau_motor_{};
  JointArray tau_ext_{};
  double time_constant_;
  double inertia_;
  double friction_;
  bool impedance_ = false;
};

/// Faults injected on the link (probabilities per datagram, seeded).
struct FaultConfig {
  double loss = 0.0;       ///< drop a measurement datagram; independently, drop an answer
  double delay = 0.0;      ///< hold a measurement back 1..max_delay_cycles cycles
  int max_delay_cycles = 3;
  double reorder = 0.0;    ///< send a measurement after the next one
  double duplicate = 0.0;  ///< send a measurement twice
  double corrupt = 0.0;    ///< flip 1..4 random bits anywhere in a measurement
  double truncate = 0.0;   ///< send only a random prefix of a measurement
  uint32_t seed = 1;
};

struct EmulatorConfig {
  std::string remote = "127.0.0.1:49938";  ///< where kitt-fri listens
  std::string bind_address = "127.0.0.1";  ///< the KRC's own socket
  uint16_t bind_port = 0;                   ///< 0: ephemeral
  double cycle = 0.001;                     ///< s, 0.001..0.1 (friOpen argument)
  double open_delay = 0.01;                 ///< s in OFF before friOpen
  double krl_poll = 0.012;                  ///< s between KRL script polls
  double drives_on_delay = 0.02;            ///< s after friStart until the drives are on
  bool drives_on_in_monitor = false;
  double start_tolerance = 1e-4;            ///< rad, jntPos vs set-point at friStart
  double krc_step_scale = 1.0;              ///< KRC step limit as a fraction of the velocity limit
  JointArray velocity_limit = {1.919862177, 1.919862177, 2.234021443, 2.234021443,
                               3.560471674, 3.211405824, 3.211405824};  ///< rad/s (LWR 4+)
  bool lockstep = false;                    ///< true: latency does not count for quality
  int32_t strategy = 10;                    ///< KRL strategy at start (10 or 30)
  double monitor_stiffness = 1000.0;        ///< Nm/rad, $STIFFNESS.AXISSTIFFNESS in monitor mode
  double monitor_damping = 0.7;             ///< $STIFFNESS.AXISDAMPING in monitor mode
  FaultConfig faults;

  /// @throws core::ConfigError naming the field.
  void validate() const;
};

struct EmulatorStats {
  int64_t cycles = 0;
  int64_t datagrams_sent = 0;      ///< measurement datagrams put on the wire (faults included)
  int64_t datagrams_dropped = 0;   ///< dropped by the loss fault
  int64_t answers = 0;             ///< command datagrams received
  int64_t answers_on_time = 0;
  int64_t answers_late = 0;        ///< echoing an older datagram, or a second answer
  int64_t answers_rejected = 0;    ///< failed decodeCommand
  int64_t answers_dropped = 0;     ///< dropped by the loss fault
  int64_t missed = 0;              ///< datagrams without an on-time answer
  int64_t interpolation_errors = 0;
  int64_t fallbacks = 0;           ///< CMD -> MON because of quality
  int64_t command_entries = 0;     ///< successful friStart
  int64_t restarts = 0;
  int64_t cycles_in_command = 0;   ///< cycles in CMD with drives on
  JointArray max_step{};           ///< rad, largest set-point step per joint while commanded
  double max_step_ratio = 0.0;     ///< max over joints of step / (velocity limit * cycle)
  int64_t strategy_changes = 0;    ///< KRL strategy switches (monitor mode only)
  int64_t strategy_refusals = 0;   ///< strategy 30 asked with a plant that cannot model it
  int64_t start_refusals = 0;      ///< friStart refused: cmdFlags do not fit the strategy
  int64_t command_errors = 0;      ///< in CMD: cmdFlags changed or invalid impedance (-> MON)
  int64_t cycles_in_impedance = 0;  ///< cycles in CMD, drives on, strategy 30
  double min_stiffness = 1e300;    ///< Nm/rad, smallest stiffness applied in CMD (strategy 30)
  double max_stiffness = 0.0;      ///< Nm/rad, largest
  double max_stiffness_change = 0.0;  ///< Nm/rad, largest change per cycle in CMD
  double max_damping_change = 0.0;    ///< largest damping change per cycle in CMD
  double max_torque_change = 0.0;     ///< Nm, largest added-torque change per cycle in CMD
  double max_abs_torque = 0.0;        ///< Nm, largest |added torque| applied in CMD
};

class KrcEmulator {
 public:
  /// Opens the socket. @throws core::ConfigError on invalid configuration or socket errors.
  KrcEmulator(const EmulatorConfig& config, Plant& plant);

  /// One KRC cycle: account for the previous datagram's answer, run the KRL script and the
  /// state machine, advance the plant, send the next measurement datagram (through the faults).
  void tick();
  /// Read answers for up to @p timeout_ms; returns as soon as an answer echoing the latest
  /// datagram arrived (true if it was accepted, false if the loss fault dropped it).
  bool awaitAnswer(int timeout_ms);
  /// Free-running: tick every cycle by the wall clock for @p duration seconds (<= 0: until
  /// @p stop is set).
  void run(double duration, const std::atomic<bool>* stop = nullptr);

  /// KRC restart: OFF for @p silent_cycles, then friOpen with counter and clock from 0.
  void restart(int silent_cycles);
  void setFaults(const FaultConfig& faults);

  /// True when this cycle's datagram went out unmodified (so an answer should come).
  bool answerExpected() const { return answer_expected_; }
  State state() const { return state_; }
  Quality quality() const { return quality_; }
  bool drivesOn() const { return power_ != 0; }
  int32_t krlStatus() const { return krl_status_; }
  /// The KRL program's strategy (10 or 30).
  int32_t strategy() const { return strategy_; }
  /// The impedance applied in the last cycle (strategy 30).
  const JointImpedance& impedance() const { return impedance_; }
  const JointArray& setpoint() const { return setpoint_; }
  const EmulatorStats& stats() const { return stats_; }
  uint16_t localPort() const { return socket_.localPort(); }
  double robotTime() const { return time_; }

 private:
  struct Pending {
    int64_t release_cycle;
    std::vector<uint8_t> bytes;
  };
  void finishCycle();
  void runKrl();
  void enterMonitor();
  void interpolationError();
  void commandError();
  void applyImpedance();
  void updateQuality();
  void buildMeasurement();
  void sendWithFaults();
  void sendNow(const std::vector<uint8_t>& bytes);
  void handleAnswer(long length);
  double uniform() { return uniform_(rng_); }

  EmulatorConfig config_;
  Plant& plant_;
  UdpSocket socket_;
  Endpoint remote_;
  std::mt19937 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};

  State state_ = State::kOff;
  Quality quality_ = Quality::kUnacceptable;
  uint16_t power_ = 0;
  int32_t krl_status_ = 0;
  int64_t cycle_index_ = 0;
  int64_t off_until_cycle_ = 0;
  int64_t next_krl_cycle_ = 0;
  int64_t drives_on_cycle_ = 0;
  double time_ = 0.0;
  uint16_t seq_ = 0;
  uint16_t last_answer_seq_ = 0;
  bool outstanding_ = false;   ///< a datagram was sent this cycle
  bool answered_ = false;      ///< ... and its answer arrived
  bool answer_expected_ = false;
  bool answer_arrived_ = false;  ///< an answer echoing the latest datagram came (even if lost)
  bool closed_ = false;        ///< friClose was called
  int64_t sent_at_us_ = 0;
  double last_latency_ = 0.0;

  JointArray ipo_{};        ///< KRL interpolator position (cmdJntPos)
  JointArray setpoint_{};   ///< total set-point (cmdJntPos + offset)
  JointArray last_jnt_pos_{};  ///< jntPos of the last on-time answer
  bool have_answer_ = false;
  int32_t request_ = 0;
  int32_t requested_strategy_ = 0;
  int32_t strategy_ = 10;
  uint32_t last_flags_ = 0;      ///< cmdFlags of the last on-time answer
  uint32_t command_flags_ = 0;   ///< cmdFlags at friStart (fixed in command mode)
  JointImpedance impedance_;     ///< applied in command mode (strategy 30)
  JointImpedance answer_impedance_;  ///< of the last on-time answer

  std::array<uint8_t, 100> window_{};   ///< 1 = answered on time
  std::array<double, 100> latency_{};
  int window_pos_ = 0;
  int consecutive_misses_ = 0;

  MsrData msr_{};
  PlantMeasurement measurement_;
  std::vector<uint8_t> tx_;
  std::array<uint8_t, 2048> rx_{};
  std::deque<Pending> pending_;
  EmulatorStats stats_;
};

}  // namespace kitt::fri
