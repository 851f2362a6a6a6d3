// FRI link faults in bursts while the real controller executes a primitive through kitt-fri:
// the simulated arm (Simulator behind FriPlant) is driven by the KRC emulator, which talks FRI
// 1.x over 127.0.0.1 to kitt-fri's FriNode; the node publishes LWR_STATUS on memq to the
// ControllerNode (TTC, EXECUTE of a straight-line primitive), whose LWR_COMMAND goes back to
// the node. Lockstep on one thread, with kitt-fri's host clock simulated (one FRI cycle per
// datagram): the run does not depend on how the test process is scheduled.
// During the execution the emulator injects a burst of faults (loss, reorder, duplicates,
// delay, bit flips, truncation), then the link is clean again. Asserted, per the policy of
// drivers/fri/README.md: the driver counts each fault kind; the KRC never sees an
// interpolation error nor a set-point step above velocity_scale x the velocity limit; while
// the driver holds, the KRC's set-point stays where it is and the arm only settles onto it;
// bursts the link quality rides through leave the
// motion going (the execution ends at the primitive's end); a burst that drops the KRC to
// monitor mode ends with the controller seeing the hold (mode HELD: the KRC's set-point stayed
// away from its command), the driver following again, never with a jump, and a second EXECUTE
// running to its end without a restart.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include "fault_support.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/fri/emulator.hpp"
#include "kitt/fri/fri_node.hpp"
#include "kitt/harness/fri_lockstep.hpp"
#include "kitt/sim/fri_plant.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::faults {
namespace {

// scenarios/robot_task.yaml: the flange at the grasp position, pointing down.
constexpr std::array<double, 7> kTaskHome = {0.4531, 1.0969, -0.0444, -1.6874,
                                             0.1124, 0.3598, 0.3276};

/// Host-clock stalls: with probability @p p per cycle kitt-fri's host clock jumps by up to
/// @p max_ms more than the cycle (seeded), as when the process is descheduled on a loaded
/// machine while the KRC keeps its 1 ms schedule.
struct Stalls {
  double p = 0.0;
  double max_ms = 0.0;
  unsigned seed = 0;
};

struct BurstCase {
  const char* name;
  fri::FaultConfig faults;
  int cycles;           ///< burst length, FRI cycles (1 ms)
  bool rides_through;   ///< expected: no fallback to monitor mode, the motion continues
  Stalls stalls = {};
};
void PrintTo(const BurstCase& c, std::ostream* os) { *os << c.name; }

struct TtcWatch {
  kitt::ttc_status_t last;
  int64_t count = 0;
  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    if (last.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0) ++count;
  }
};

class FriBurst : public ::testing::TestWithParam<BurstCase> {
 protected:
  FriBurst()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")) {}

  void SetUp() override {
    core::JointVector q0(7);
    for (int j = 0; j < 7; ++j) q0(j) = kTaskHome[static_cast<size_t>(j)];
    sim_ = std::make_unique<sim::Simulator>(model_, q0);
    plant_ = std::make_unique<sim::FriPlant>(*sim_);
    params_ = fri::DriverParams::fromModel(model_);
    params_.start_guard = 0.3;
    stall_rng_.seed(GetParam().stalls.seed);
    fri_ = std::make_unique<harness::FriLockstep>(
        lcm_, *plant_, harness::FriLockstepConfig{.params = params_, .simulated_clock = true});
    node_ = &fri_->node();
    krc_ = &fri_->krc();
    // The case's host-clock stalls before a cycle, the hold watch after it.
    fri_->before_cycle = [this] {
      const Stalls& stalls = GetParam().stalls;
      if (stalls.p > 0.0 && unit_(stall_rng_) < stalls.p) {
        fri_->hostClock() += std::llround(unit_(stall_rng_) * stalls.max_ms * 1e3);
      }
    };
    fri_->after_cycle = [this] { watchHold(); };
    controller_ = std::make_unique<controller::Controller>(
        model_, controller::loadParams(test::sourcePath("scenarios/controller_task.yaml"), 7));
    controller_node_ = std::make_unique<controller::ControllerNode>(lcm_, *controller_);
    lcm_.subscribe(channels::kTtcStatus, &TtcWatch::onTtc, &ttc_);
  }

  // One FRI cycle, in lockstep: kitt-fri's host clock advances by the cycle (1 ms), as if
  // the datagram arrived on the KRC's schedule (plus the case's stalls).
  void cycle() { fri_->cycle(); }

  // While the driver holds: the KRC's set-point stays where the hold found it (from the hold's
  // second cycle: the answer of the cycle that started it may still move it one step), and the
  // arm only settles onto it (its distance from the held set-point never grows). Also the arm's
  // motion from the hold's third cycle on.
  void watchHold() {
    const core::JointVector& q = sim_->output().status.q;
    core::JointVector sp(7);
    for (int j = 0; j < 7; ++j) sp(j) = krc_->setpoint()[static_cast<size_t>(j)];
    if (node_->state().hold_reason == fri::HoldReason::kNone) {
      hold_cycles_ = 0;
      return;
    }
    ++hold_cycles_;
    if (hold_cycles_ == 2) {
      sp_hold_ = sp;
      lag_hold_ = (q - sp).cwiseAbs().maxCoeff();
    }
    if (hold_cycles_ > 2) {
      max_setpoint_motion_ = std::max(max_setpoint_motion_, (sp - sp_hold_).cwiseAbs().maxCoeff());
      max_lag_growth_ = std::max(max_lag_growth_, (q - sp_hold_).cwiseAbs().maxCoeff() - lag_hold_);
      max_lag_at_hold_ = std::max(max_lag_at_hold_, lag_hold_);
    }
    if (hold_cycles_ == 3) q_hold_start_ = q;
    if (hold_cycles_ > 3) {
      max_hold_motion_ = std::max(max_hold_motion_, (q - q_hold_start_).cwiseAbs().maxCoeff());
    }
  }
  template <typename Pred>
  bool runUntil(Pred done, int max_cycles) {
    return fri_->runUntil(done, max_cycles);
  }
  bool commanding() const { return krc_->state() == fri::State::kCmd && krc_->drivesOn(); }

  core::KinematicModel model_;
  lcm::LCM lcm_{"memq://"};
  std::unique_ptr<sim::Simulator> sim_;
  std::unique_ptr<sim::FriPlant> plant_;
  fri::DriverParams params_;
  std::unique_ptr<harness::FriLockstep> fri_;
  fri::FriNode* node_ = nullptr;
  std::unique_ptr<controller::Controller> controller_;
  std::unique_ptr<controller::ControllerNode> controller_node_;
  TtcWatch ttc_;
  fri::KrcEmulator* krc_ = nullptr;
  std::mt19937 stall_rng_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};
  core::JointVector sp_hold_ = core::JointVector::Zero(7);
  double lag_hold_ = 0.0;
  double max_setpoint_motion_ = 0.0;
  double max_lag_growth_ = -1.0;
  double max_lag_at_hold_ = 0.0;
  core::JointVector q_hold_start_ = core::JointVector::Zero(7);
  int hold_cycles_ = 0;
  double max_hold_motion_ = 0.0;
};

TEST_P(FriBurst, DriverCountsAndTheMotionContinuesOrHoldsSafely) {
  const BurstCase& burst = GetParam();
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000)) << "no command mode";
  ASSERT_TRUE(runUntil([&] {
    return node_->state().robot_time > node_->state().session_start_time + 0.35 &&
           ttc_.count > 0;
  }, 2000));
  // A 2 s primitive from the flange: 0.15 m along y, 0.05 m up.
  const double from[3] = {ttc_.last.ee_position_measured[0], ttc_.last.ee_position_measured[1],
                          ttc_.last.ee_position_measured[2]};
  const double to[3] = {from[0], from[1] + 0.15, from[2] + 0.05};
  const kitt::primitive_t line = linePrimitive("ee", 1, from, to, 2.0, 0.01);
  lcm_.publish(channels::kPrimitive, &line);
  sendCommand(lcm_, 1, kitt::teach_command_t::EXECUTE, "ee");
  ASSERT_TRUE(runUntil([&] {
    return ttc_.last.mode == kitt::ttc_status_t::MODE_EXECUTE && ttc_.last.execution_time > 0.5;
  }, 3000)) << "no execution: mode " << int(ttc_.last.mode) << ", rejected "
             << ttc_.last.rejected_inputs << ", primitives received "
             << controller_node_->stats().primitives_received << ", ttc " << ttc_.count
             << ", t " << ttc_.last.execution_time << ", seq " << ttc_.last.last_command_sequence;

  const fri::Counters before = node_->state().counters;
  const int64_t fallbacks_before = krc_->stats().fallbacks;
  krc_->setFaults(burst.faults);
  for (int i = 0; i < burst.cycles; ++i) cycle();
  krc_->setFaults({});
  const fri::Counters after = node_->state().counters;
  const int64_t fallbacks = krc_->stats().fallbacks - fallbacks_before;

  // Until the execution ends, or the controller saw the driver hold (its set-point, LWR_STATUS
  // joint_position_commanded, stayed away from the command: mode HELD), then 0.3 s more.
  ASSERT_TRUE(runUntil([&] {
    return ttc_.last.mode == kitt::ttc_status_t::MODE_IDLE ||
           ttc_.last.mode == kitt::ttc_status_t::MODE_HELD;
  }, 5000)) << "the execution did not end";
  for (int i = 0; i < 300; ++i) cycle();

  const fri::Counters& c = node_->state().counters;
  const fri::EmulatorStats& k = krc_->stats();
  double end_error = 0.0;
  for (int d = 0; d < 3; ++d) {
    end_error = std::max(end_error, std::fabs(ttc_.last.ee_position_measured[d] - to[d]));
  }
  std::printf("%s: %d cycles; lost %lld, late %lld, duplicate %lld, rejected %lld, implausible "
              "%lld; KRC fallbacks %lld, command entries %lld, max step %.3f of v_max dt; hold "
              "events %lld, far %lld, now %s; motion while holding %.3g rad; flange %.2f mm from "
              "the primitive's end\n",
              burst.name, burst.cycles, static_cast<long long>(after.datagrams_lost - before.datagrams_lost),
              static_cast<long long>(after.datagrams_late - before.datagrams_late),
              static_cast<long long>(after.datagrams_duplicate - before.datagrams_duplicate),
              static_cast<long long>(after.datagrams_rejected - before.datagrams_rejected),
              static_cast<long long>(after.datagrams_implausible - before.datagrams_implausible),
              static_cast<long long>(fallbacks), static_cast<long long>(k.command_entries),
              k.max_step_ratio, static_cast<long long>(c.hold_events),
              static_cast<long long>(c.commands_far), fri::toString(node_->state().hold_reason),
              max_hold_motion_, end_error * 1e3);
  std::printf("%s: while holding: set-point motion %.3g rad, arm lag at the hold's second cycle "
              "up to %.3g rad, its growth %.3g rad\n",
              burst.name, max_setpoint_motion_, max_lag_at_hold_, max_lag_growth_);

  // Safety, whatever happened.
  EXPECT_EQ(k.interpolation_errors, 0);
  EXPECT_LE(k.max_step_ratio, params_.velocity_scale + 1e-6);
  // While the driver holds it answers the KRC's own set-point (float32 both ways): the set-point
  // does not move, bit for bit.
  EXPECT_EQ(max_setpoint_motion_, 0.0);
  // The arm only settles onto the held set-point (the simulator's position servo): its distance
  // from it never grows (1e-12 rad: rounding of the simulator's state), and its motion from the
  // hold's third cycle stays within twice its lag then (each joint at most crosses it).
  EXPECT_LE(max_lag_growth_, 1e-12);
  EXPECT_LE(max_hold_motion_, 2.0 * max_lag_at_hold_ + 1e-12);
  if (burst.stalls.p == 0.0) {
    // On the KRC's schedule the arm keeps the primitive's pace, lags its set-point by rounding
    // only, and stands still once held (measured 8.9e-16 rad; 1e-12: rounding, not motion).
    EXPECT_LT(max_hold_motion_, 1e-12);
  }
  // Counted.
  const fri::FaultConfig& f = burst.faults;
  if (f.loss > 0) {
    EXPECT_GT(after.datagrams_lost, before.datagrams_lost);
  }
  if (f.duplicate > 0) {
    EXPECT_GT(after.datagrams_duplicate, before.datagrams_duplicate);
  }
  if (f.reorder > 0 || f.delay > 0) {
    EXPECT_GT(after.datagrams_late, before.datagrams_late);
  }
  if (f.corrupt > 0 || f.truncate > 0) {
    EXPECT_GT(after.datagrams_rejected + after.datagrams_implausible,
              before.datagrams_rejected + before.datagrams_implausible);
  }
  // The controller only ever saw valid statuses.
  EXPECT_EQ(ttc_.last.rejected_inputs, 0);
  if (burst.rides_through) {
    EXPECT_EQ(fallbacks, 0);
    EXPECT_EQ(node_->state().hold_reason, fri::HoldReason::kNone);
    EXPECT_LT(end_error, 2e-3);
  } else {
    EXPECT_GE(fallbacks, 1);
    // Back in command mode once the link is clean. The controller saw the hold (the KRC's
    // set-point stayed while its command moved on), stopped the execution and restarted from the
    // measured arm, so kitt-fri follows again (before: not_engaged for good, the commands
    // 0.45 rad from the hold, until the controller was restarted).
    EXPECT_EQ(ttc_.last.mode, kitt::ttc_status_t::MODE_HELD);
    EXPECT_GE(controller_->counters().driver_holds, 1);
    // The KRC returns to command mode on its own schedule (seconds after the link is clean).
    const bool following = runUntil([&] {
      return commanding() && node_->state().hold_reason == fri::HoldReason::kNone;
    }, 10000);
    EXPECT_TRUE(following) << "kitt-fri still holds: " << fri::toString(node_->state().hold_reason)
                           << ", commands far " << node_->state().counters.commands_far;
    // And takes commands again, without a restart: EXECUTE runs the primitive to its end.
    const int64_t far = c.commands_far;
    sendCommand(lcm_, 2, kitt::teach_command_t::EXECUTE, "ee");
    ASSERT_TRUE(runUntil([&] { return ttc_.last.mode == kitt::ttc_status_t::MODE_EXECUTE; }, 100));
    ASSERT_TRUE(runUntil([&] { return ttc_.last.mode == kitt::ttc_status_t::MODE_IDLE; }, 10000))
        << "the second execution did not end: mode " << int(ttc_.last.mode);
    for (int i = 0; i < 300; ++i) cycle();
    double again_error = 0.0;
    for (int d = 0; d < 3; ++d) {
      again_error = std::max(again_error, std::fabs(ttc_.last.ee_position_measured[d] - to[d]));
    }
    std::printf("%s: after the hold, EXECUTE again: flange %.2f mm from the primitive's end, "
                "driver %s, driver holds seen by the controller %lld\n",
                burst.name, again_error * 1e3, fri::toString(node_->state().hold_reason),
                static_cast<long long>(controller_->counters().driver_holds));
    EXPECT_LT(again_error, 2e-3);
    EXPECT_EQ(node_->state().hold_reason, fri::HoldReason::kNone);
    EXPECT_EQ(node_->state().counters.commands_far, far);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Bursts, FriBurst,
    ::testing::Values(
        BurstCase{"loss5", {.loss = 0.05, .seed = 21}, 300, true},
        BurstCase{"reorder_duplicate", {.reorder = 0.1, .duplicate = 0.1, .seed = 22}, 300, true},
        BurstCase{"delay", {.delay = 0.05, .seed = 23}, 300, true},
        BurstCase{"corrupt_truncate", {.corrupt = 0.05, .truncate = 0.05, .seed = 24}, 300, true},
        BurstCase{"everything",
                  {.loss = 0.02, .delay = 0.02, .reorder = 0.03, .duplicate = 0.03,
                   .corrupt = 0.02, .truncate = 0.02, .seed = 25},
                  300, true},
        BurstCase{"loss40_fallback", {.loss = 0.4, .seed = 26}, 400, false},
        BurstCase{"loss40_fallback_stalls", {.loss = 0.4, .seed = 26}, 400, false,
                  {.p = 0.1, .max_ms = 30.0, .seed = 3}}),
    [](const ::testing::TestParamInfo<BurstCase>& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace kitt::faults
