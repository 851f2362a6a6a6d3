#pragma once
/// @file
/// FriSimNode: `kitt-sim --fri HOST:PORT`, the robot side of FRI 1.x with the Simulator as the
/// joint model. The KRC emulator (kitt::fri::KrcEmulator) drives a FriPlant over UDP toward a
/// kitt-fri driver; kitt-fri then publishes LWR_STATUS and takes LWR_COMMAND, and the only LCM
/// traffic this node takes is SIM_PUSH (the simulated human's pushes from a session or a test).
///
/// Real-time contract:
///  1. Clock owner: the emulator's FRI cycle. Lockstep: each cycle waits for kitt-fri's answer
///     up to lockstep_timeout (wall clock), so simulated time runs as fast as the driver answers.
///     Paced: one cycle per `cycle` seconds of wall clock; the answer is awaited until the
///     cycle's deadline; a node more than 100 ms behind re-synchronises instead of bursting.
///  2. Period: the FRI cycle (`cycle`, 1 ms by default); FriPlant runs round(cycle / dt)
///     simulator steps per cycle.
///  3. Pushes: SIM_PUSH messages are handled between cycles and start with the next simulator
///     step; an undecodable or invalid push is counted as rejected by the Simulator.
///  4. Fault bursts: requestBurst() (async-signal-safe: kitt-sim calls it on SIGUSR1) or
///     burst_at start the link faults of `burst` (the emulator's FaultConfig: loss, delay, ...)
///     at the next cycle, for burst_duration of robot time; then the link is clean again. A
///     40 % loss for 0.4 s drops the KRC to monitor mode (tests/integration/faults/README.md).
///  5. Not real-time itself (a simulator): cycle() may print a line when the FRI state changes
///     or a burst starts or ends.
///
/// Tests drive it in-process: tick() then, after the driver's node has answered on the same
/// thread, finishCycle() (or cycle() when the driver runs in another thread or process).

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "kitt/fri/emulator.hpp"
#include "kitt/sim/fri_plant.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/sim_push_t.hpp"

namespace kitt::sim {

struct FriSimConfig {
  std::string remote;                   ///< kitt-fri's HOST:PORT (IPv4)
  std::string bind_address = "0.0.0.0";  ///< the KRC socket's local IPv4 address
  double cycle = 0.001;                 ///< FRI cycle, s (0.001..0.1)
  bool lockstep = false;                ///< wait for each answer instead of the wall clock
  double lockstep_timeout = 0.5;        ///< lockstep: wait for an answer, s (wall clock)
  double duration = 0.0;                ///< robot time to run, s (0: until stopped)
  bool log_state_changes = true;        ///< print FRI state changes to stderr
  fri::FaultConfig burst;               ///< the link faults of a burst
  double burst_duration = 0.4;          ///< s of robot time a burst lasts (> 0)
  double burst_at = -1.0;               ///< robot time of a scheduled burst, s (< 0: none)
};

struct FriSimStats {
  int64_t pushes_received = 0;   ///< SIM_PUSH messages handled
  int64_t pushes_undecodable = 0;
  int64_t state_changes = 0;     ///< FRI state changes seen at the end of a cycle
  int64_t bursts = 0;            ///< fault bursts started
};

class FriSimNode {
 public:
  /// Subscribes SIM_PUSH on @p lcm and opens the KRC socket toward config.remote. @p lcm and
  /// @p sim must outlive the node.
  /// @throws core::ConfigError naming the option on a bad remote, cycle, timeout or duration,
  /// or when @p sim is not a position-mode 7-joint simulator.
  FriSimNode(lcm::LCM& lcm, Simulator& sim, const FriSimConfig& config);
  ~FriSimNode();
  FriSimNode(const FriSimNode&) = delete;
  FriSimNode& operator=(const FriSimNode&) = delete;

  /// The first half of a cycle: the KRC sends its datagram (monitor or command).
  void tick();
  /// The second half: wait up to @p timeout_ms for the answer when one is expected, handle the
  /// pushes that arrived, note a state change.
  void finishCycle(int timeout_ms);
  /// One whole cycle with the configured waits (lockstep or paced); the paced wait sleeps until
  /// the cycle's deadline.
  void cycle();
  /// cycle() until @p stop or the duration. Prints the emulator's counters at the end.
  void run(const std::atomic<bool>& stop);
  /// True once `duration` of robot time has run (never when duration is 0).
  bool finished() const;
  /// Start a fault burst at the next cycle. Async-signal-safe (a lock-free atomic store).
  void requestBurst() { burst_requested_.store(true, std::memory_order_relaxed); }

  const fri::KrcEmulator& krc() const { return *krc_; }
  const FriPlant& plant() const { return plant_; }
  const FriSimStats& stats() const { return stats_; }
  const FriSimConfig& config() const { return config_; }

 private:
  void onPush(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void endCycle();
  void updateBurst();

  lcm::LCM& lcm_;
  FriSimConfig config_;
  FriPlant plant_;
  std::unique_ptr<fri::KrcEmulator> krc_;
  lcm::Subscription* sub_push_ = nullptr;
  kitt::sim_push_t push_msg_;
  fri::State last_state_;
  int64_t deadline_ns_ = 0;  // steady clock, paced mode (0: before the first cycle)
  std::atomic<bool> burst_requested_{false};
  bool bursting_ = false;
  double burst_end_ = 0.0;  // robot time, s
  FriSimStats stats_;
};

}  // namespace kitt::sim
