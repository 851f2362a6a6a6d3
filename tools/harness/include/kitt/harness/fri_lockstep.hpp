#pragma once
/// @file
/// kitt-fri's FriNode and the KRC emulator over 127.0.0.1 in lockstep on one thread, for tests:
/// cycle() is one KRC tick, the node's answer to it (and the LCM traffic it causes on the
/// node's bus, e.g. memq to an in-process controller) and the emulator's wait for the answer.
/// Library kitt_harness_fri (it links the driver and the emulator). Not real-time.

#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <functional>
#include <memory>

#include "kitt/fri/emulator.hpp"
#include "kitt/fri/fri_node.hpp"

namespace kitt::harness {

struct FriLockstepConfig {
  fri::DriverParams params;  ///< kitt-fri's
  fri::FaultConfig faults{};  ///< the emulator's link faults from the start
  /// true: kitt-fri's host clock is simulated, one 1 ms cycle per cycle() (hostClock() to
  /// advance it more, e.g. a stall), so the controller's time does not depend on how the test is
  /// scheduled; false: the host's clock, as kitt-fri runs.
  bool simulated_clock = false;
  /// kitt-fri's guided sign check (fri/sign_check.hpp) and the model it needs.
  fri::SignCheckParams sign_check{};
  const core::KinematicModel* model = nullptr;
};

class FriLockstep {
 public:
  /// Binds the node on an ephemeral port of 127.0.0.1 (LWR_COMMAND on @p lcm) and points the
  /// emulator, which drives @p plant, at it. @throws core::ConfigError from either.
  FriLockstep(lcm::LCM& lcm, fri::Plant& plant, const FriLockstepConfig& config);

  /// One FRI cycle: before_cycle, the tick, the answer, after_cycle.
  void cycle();
  /// Cycles until @p done holds (checked after each cycle) or @p max_cycles; returns done.
  template <typename Pred>
  bool runUntil(Pred done, int max_cycles) {
    for (int i = 0; i < max_cycles; ++i) {
      cycle();
      if (done()) return true;
    }
    return false;
  }

  fri::FriNode& node() { return *node_; }
  fri::KrcEmulator& krc() { return *krc_; }
  /// The simulated host clock, µs (meaningful with simulated_clock).
  int64_t& hostClock() { return host_us_; }

  /// Called at the start and at the end of every cycle when set (e.g. a clock stall, a check).
  std::function<void()> before_cycle;
  std::function<void()> after_cycle;

 private:
  bool simulated_clock_;
  int64_t host_us_ = 0;
  std::unique_ptr<fri::FriNode> node_;
  std::unique_ptr<fri::KrcEmulator> krc_;
};

}  // namespace kitt::harness
