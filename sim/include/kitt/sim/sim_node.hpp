#pragma once
/// @file
/// SimNode: the LCM edge of kitt-sim. It speaks exactly the driver's channels (kitt-fri):
/// publishes LWR_STATUS every simulated cycle, LWR_FRI_STATE at 100 Hz and SIM_WORLD at 10 Hz;
/// subscribes LWR_COMMAND and SIM_PUSH. The simulation itself is the Simulator (no I/O).
///
/// Real-time contract:
///  1. Clock owner: the node. Free running (`rate` > 0) it paces simulated time at `rate` times
///     wall-clock time; `rate` = 0 steps as fast as possible. In lockstep it steps only when the
///     command whose utime echoes the last status arrives, or when lockstep_timeout (wall clock)
///     passes without it (a miss: counted, the last command is kept until the stale rule holds).
///     Before the first answer ever, lockstep re-publishes the same status every
///     republish_period (no simulated time passes), so start order does not matter.
///     Gated lockstep (`gate`): in addition, a step is taken only while the simulated time is
///     below the largest SIM_GATE step_until received (0 at start), and it never counts a
///     miss: it waits for the answer however long it takes (a wall-clock deadline would make
///     the run depend on the machine's load; the session driver that gates the sim watches its
///     processes and has its own deadlines). The driver gates the sim so its commands land at
///     the same simulated time in every run (tools/session).
///  2. Period: dt of the Simulator (1 ms), one LWR_STATUS per step, utime = simulated time (µs,
///     starting at 0).
///  3. First cycle: the status of utime 0 is published before any step.
///  4. Overrun (free running at rate > 0): if the node falls more than 100 ms behind, it
///     re-synchronises instead of bursting.
///  5. Staleness: the Simulator's start-up guard, stale timeout, clamping and rejection rules
///     apply in every mode; undecodable commands are counted as rejected (and logged at most
///     once per second).
///  6. Forbidden in the step: allocation, locks, printing, throwing. LCM handlers never throw;
///     they decode into preallocated messages and only record what arrived.
///  7. No RT scheduling is requested (a simulator).
///
/// Tests drive the node in-process: construct it on an lcm::LCM("memq://") shared with the other
/// node (memq is private to one LCM instance), then call spinOnce() in a loop.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "kitt/core/channels.hpp"
#include "kitt/core/robot_state.hpp"
#include "kitt/gripper_command_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/sim_cue_t.hpp"
#include "kitt/sim_gate_t.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/sim_world_t.hpp"

namespace kitt::sim {

/// Pacing and publishing options of the node.
struct SimNodeConfig {
  /// Lockstep with the commander (see the contract above).
  bool lockstep = false;
  /// Lockstep only: also wait for SIM_GATE (see the contract above).
  bool gate = false;
  /// Free running: simulated seconds per wall-clock second (1 = real time, 0 = unpaced).
  double rate = 1.0;
  /// Lockstep: wall-clock wait for the answering command before counting a miss, s.
  double lockstep_timeout = 0.5;
  /// Lockstep: re-publish period of the first status until a commander answers, s (wall).
  double republish_period = 0.005;
  /// Stop after this much simulated time, s (0 = run until stopped).
  double duration = 0.0;
  /// Publish LWR_FRI_STATE every this many steps (10 -> 100 Hz at 1 kHz).
  int fri_state_every = 10;
  /// Publish SIM_WORLD every this many steps (100 -> 10 Hz at 1 kHz).
  int world_every = 100;
  /// Log rejected commands to stderr (at most once per second).
  bool log_rejections = true;
  /// The arm's channels (status, command, FRI state; kitt/core/channels.hpp).
  kitt::channels::ArmChannels channels;
};

/// Node statistics (for tests and the final summary).
struct SimNodeStats {
  int64_t steps = 0;
  int64_t statuses_published = 0;
  int64_t republished = 0;   ///< lockstep re-publications before the first answer
  int64_t misses = 0;        ///< lockstep timeouts
  int64_t commands_received = 0;
  int64_t undecodable = 0;   ///< LCM decode failed
  int64_t pushes_received = 0;
  int64_t gates_received = 0;
  int64_t gripper_commands = 0;  ///< GRIPPER_COMMAND messages decoded
  int64_t cues_received = 0;     ///< SIM_CUE messages decoded
  int64_t cues_unused = 0;       ///< cues no pending interaction waited for
};

/// LCM node around a Simulator.
class SimNode {
 public:
  /// Subscribes LWR_COMMAND, SIM_PUSH, SIM_CUE and GRIPPER_COMMAND on @p lcm. Both references must outlive the node.
  /// @throws core::ConfigError on bad options (rate < 0, timeouts <= 0, decimations < 1).
  SimNode(lcm::LCM& lcm, Simulator& sim, const SimNodeConfig& config);
  ~SimNode();
  SimNode(const SimNode&) = delete;
  SimNode& operator=(const SimNode&) = delete;

  /// Handle what has arrived (waiting at most @p max_wait_ms for traffic or for the next due
  /// event), then step and publish if a step is due. Publishes the first status on the first
  /// call. Returns false once `duration` of simulated time has passed.
  bool spinOnce(int max_wait_ms = 10);

  /// spinOnce() until @p stop becomes true or the duration is reached.
  void run(const std::atomic<bool>& stop);

  /// True once the configured duration has been simulated.
  bool finished() const;

  const SimNodeStats& stats() const { return stats_; }
  const Simulator& simulator() const { return sim_; }
  const SimNodeConfig& config() const { return config_; }

 private:
  using Clock = std::chrono::steady_clock;

  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onPush(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onGate(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onCue(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onGripper(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  bool gateOpen() const;
  void waitForTraffic(Clock::time_point until);
  void drain();
  void doStep(Clock::time_point now);
  void publishStatus();
  void publishFriState();
  void publishWorld();
  void logRejections(Clock::time_point now);

  lcm::LCM& lcm_;
  Simulator& sim_;
  SimNodeConfig config_;
  lcm::Subscription* sub_command_ = nullptr;
  lcm::Subscription* sub_push_ = nullptr;
  lcm::Subscription* sub_gate_ = nullptr;
  lcm::Subscription* sub_cue_ = nullptr;
  lcm::Subscription* sub_gripper_ = nullptr;
  int64_t gate_until_ = 0;  // largest SIM_GATE step_until received, µs

  bool started_ = false;
  // What arrived since the last step.
  SimInput input_;
  bool matched_ = false;         // lockstep: the answer to the current status is in input_
  bool answered_ever_ = false;   // lockstep: a commander has answered at least once
  int64_t last_consumed_utime_ = -1;
  Clock::time_point status_time_;     // wall time the current status was (first) published
  Clock::time_point last_publish_;
  Clock::time_point next_step_;
  Clock::time_point last_log_;
  int64_t logged_rejected_ = 0;
  double answer_rate_ = 0.0;
  double miss_rate_ = 0.0;
  double latency_ = 0.0;
  double jitter_ = 0.0;

  kitt::lwr_command_t command_msg_;
  kitt::sim_push_t push_msg_;
  kitt::sim_gate_t gate_msg_;
  kitt::sim_cue_t cue_msg_;
  kitt::gripper_command_t gripper_msg_;
  kitt::lwr_status_t status_msg_;
  kitt::lwr_fri_state_t fri_msg_;
  kitt::sim_world_t world_msg_;
  SimNodeStats stats_;
};

}  // namespace kitt::sim
