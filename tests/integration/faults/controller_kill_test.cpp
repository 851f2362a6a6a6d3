// kill -9 of kitt-controller in the middle of a motion (a HOME motion, an EXECUTE of a
// primitive), with kitt-sim in lockstep, both real processes over udpm in a private network
// namespace (this test process joins it to watch the bus):
//  - the sim holds within its stale timeout: LWR_FRI_STATE reports holding/no_fresh_command,
//    the measured joint velocity decays to ~0 and the arm stays where the last command put it;
//  - a restarted controller resumes from the measured position: its first commands equal the
//    measured position of the status they answer, the sim follows them again without a jump,
//    and a new motion (HOME, or the primitive again) runs to its end with bounded steps.
// Waits poll observable state with deadlines; the sim's lockstep timeout is 2 ms wall, so the
// dead controller costs 2 ms of wall time per simulated ms.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "fault_support.hpp"
#include "kitt/harness/bus_relay.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::faults {
namespace {

namespace fs = std::filesystem;
using Joints = std::array<double, 7>;

constexpr Joints kLwrHome = {0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0};  // robots/controller.yaml
// LWR 4+ velocity limits (robots/lwr4plus.urdf), rad/s.
constexpr Joints kVelocityLimit = {1.9199, 1.9199, 2.2340, 2.2340, 3.5605, 3.2114, 3.2114};

double maxAbs(const Joints& a) {
  double m = 0.0;
  for (double v : a) m = std::max(m, std::fabs(v));
  return m;
}

Joints take(const std::vector<double>& v) {
  Joints out{};
  for (size_t j = 0; j < 7 && j < v.size(); ++j) out[j] = v[j];
  return out;
}

double maxDiff(const Joints& a, const Joints& b) {
  double m = 0.0;
  for (size_t j = 0; j < 7; ++j) m = std::max(m, std::fabs(a[j] - b[j]));
  return m;
}

class ControllerKill : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    ASSERT_TRUE(enterPrivateNetwork(&why)) << why;
    dir_ = freshTempDir("kitt_faults_controller_kill");
    // A lossless bus: the sim misses a lockstep answer only when none was sent.
    relay_ = std::make_unique<harness::BusRelay>();
    lcm_ = std::make_unique<lcm::LCM>(relay_->url());
    ASSERT_TRUE(lcm_->good());
    bus_ = std::make_unique<BusMonitor>(*lcm_);
    bus_->on_status = [this](const kitt::lwr_status_t& s) {
      measured_[s.utime] = take(s.joint_position_measured);
      if (measured_.size() > 20000) measured_.erase(measured_.begin());
      speed_ = maxAbs(take(s.joint_velocity_estimated));
      if (watch_hold_) {
        const Joints q = take(s.joint_position_measured);
        if (bus_->fri_state.holding && bus_->fri_state.utime > kill_utime_) {
          if (!have_held_) {
            held_ = take(s.joint_position_commanded);
            have_held_ = true;
            hold_utime_ = s.utime;
          }
          max_hold_drift_ = std::max(max_hold_drift_, maxDiff(q, held_));
        }
        if (speed_ < 1e-3 && decayed_utime_ < 0) decayed_utime_ = s.utime;
        max_drift_from_kill_ = std::max(max_drift_from_kill_, maxDiff(q, q_at_kill_));
      }
    };
    bus_->on_command = [this](const kitt::lwr_command_t& c) {
      last_command_utime_ = c.utime;
      const Joints q = take(c.joint_position);
      if (have_previous_command_ && c.utime > previous_command_utime_) {
        for (size_t j = 0; j < 7; ++j) {
          const double step = std::fabs(q[j] - previous_command_[j]);
          // Per ms of status time (this monitor may miss a command under load).
          const double ratio =
              step / (kVelocityLimit[j] * static_cast<double>(c.utime - previous_command_utime_) * 1e-6);
          if (ratio > max_step_ratio_) {
            max_step_ratio_ = ratio;
            max_step_at_ = c.utime;
            max_step_dt_ = c.utime - previous_command_utime_;
          }
        }
      }
      previous_command_ = q;
      previous_command_utime_ = c.utime;
      have_previous_command_ = true;
      if (count_restart_commands_ && restart_commands_ < 200) {
        const auto it = measured_.find(c.utime);
        if (it != measured_.end()) {
          max_restart_jump_ = std::max(max_restart_jump_, maxDiff(q, it->second));
          ++restart_commands_;
        }
      }
    };
  }

  void TearDown() override {
    controller_.reset();
    sim_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  bool aborted() { return !sim_->running() || (controller_ && !controller_->running()); }
  bool waitFor(const std::function<bool()>& done, double timeout_s) {
    return faults::waitFor(*lcm_, done, timeout_s, [this] { return aborted(); });
  }

  void startSim() {
    sim_ = std::make_unique<Child>();
    sim_->start("kitt-sim",
                {test::binDir() + "/kitt-sim", "--lcm-url", relay_->url(), "--lockstep",
                 "--lockstep-timeout", "0.002", "--config",
                 test::sourcePath("scenarios/robot_task.yaml")},
                dir_ + "/sim.log", {.lcm_url = relay_->url()});
  }

  void startController() {
    controller_ = std::make_unique<Child>();
    controller_->start("kitt-controller",
                       {test::binDir() + "/kitt-controller", "--lcm-url", relay_->url()},
                       dir_ + "/controller." + std::to_string(++controller_starts_) + ".log",
                       {.lcm_url = relay_->url()});
    const int64_t ttcs = bus_->ttcs;
    ASSERT_TRUE(waitFor([&] { return bus_->ttcs > ttcs; }, 20.0))
        << "no TTC_STATUS from kitt-controller\n" << controller_->output() << sim_->output();
  }

  // kill -9 of the controller; then waits for the sim's hold and 0.2 s of simulated holding.
  void killControllerAndHold() {
    q_at_kill_ = take(bus_->status.joint_position_measured);
    kill_utime_ = bus_->status.utime;
    speed_at_kill_ = speed_;
    watch_hold_ = true;
    controller_->kill9();
    controller_.reset();
    ASSERT_TRUE(waitFor([&] { return have_held_ && bus_->status.utime > hold_utime_ + 200'000; },
                        20.0))
        << "the sim did not report holding\n" << sim_->output();
    watch_hold_ = false;
  }

  void restartAndCheckResume() {
    count_restart_commands_ = true;
    const int64_t hold_events = bus_->fri_state.hold_events;
    ASSERT_NO_FATAL_FAILURE(startController());
    ASSERT_TRUE(waitFor([&] { return restart_commands_ >= 200 && !bus_->fri_state.holding; },
                        20.0))
        << "the sim did not follow the restarted controller\n" << controller_->output();
    count_restart_commands_ = false;
    EXPECT_EQ(bus_->fri_state.hold_reason, "following");
    EXPECT_EQ(bus_->fri_state.hold_events, hold_events);
    // Following the new controller did not move the arm away from where it was held.
    EXPECT_LT(maxDiff(take(bus_->status.joint_position_measured), held_), 1e-6);
  }

  void report(const char* what) {
    const double stale_ms = static_cast<double>(hold_utime_ - last_command_before_hold_) * 1e-3;
    const double decay_ms =
        decayed_utime_ < 0 ? -1.0 : static_cast<double>(decayed_utime_ - kill_utime_) * 1e-3;
    std::printf("%s: speed at kill %.3f rad/s; hold %.1f ms (sim) after the last command; "
                "|qd| < 1e-3 rad/s %.1f ms (sim) after the kill; drift while held %.3g rad, "
                "from the kill %.3g rad; first 200 commands after restart vs measured %.3g rad; "
                "largest command step %.3f of v_max dt (at %lld us, %lld us after the previous)\n",
                what, speed_at_kill_, stale_ms, decay_ms, max_hold_drift_, max_drift_from_kill_,
                max_restart_jump_, max_step_ratio_, static_cast<long long>(max_step_at_),
                static_cast<long long>(max_step_dt_));
    std::printf("kill at %lld us, hold at %lld us\n", static_cast<long long>(kill_utime_),
                static_cast<long long>(hold_utime_));
    RecordProperty("speed_at_kill", std::to_string(speed_at_kill_));
    RecordProperty("restart_jump_rad", std::to_string(max_restart_jump_));
    RecordProperty("hold_drift_rad", std::to_string(max_hold_drift_));
    RecordProperty("decay_ms", std::to_string(decay_ms));
  }

  void checkHold(double speed_before) {
    EXPECT_GT(speed_before, 0.05) << "the arm was not moving when the controller died";
    // The sim holds the last applied command: no motion while held, the velocity decays.
    EXPECT_LT(max_hold_drift_, 1e-6);
    EXPECT_LT(speed_, 1e-4);
    EXPECT_GE(decayed_utime_, 0);
    // Bounded by the distance one step at the velocity limit covers during the kill's latency
    // (statuses kept coming until the signal landed): 20 ms at the velocity limit.
    EXPECT_LT(max_drift_from_kill_, 0.02 * 2.0);
    EXPECT_EQ(bus_->fri_state.hold_reason, "no_fresh_command");
    // The stale timeout (10 ms), plus up to one LWR_FRI_STATE period (10 ms) until it shows,
    // plus the commands this monitor may have missed.
    EXPECT_LE(hold_utime_ - last_command_before_hold_, 25'000);
    EXPECT_GE(bus_->fri_state.hold_events, 1);
  }

  std::string dir_;
  std::unique_ptr<harness::BusRelay> relay_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<BusMonitor> bus_;
  std::unique_ptr<Child> sim_;
  std::unique_ptr<Child> controller_;
  int controller_starts_ = 0;

  std::map<int64_t, Joints> measured_;
  double speed_ = 0.0;
  bool watch_hold_ = false;
  Joints q_at_kill_{};
  int64_t kill_utime_ = 0;
  double speed_at_kill_ = 0.0;
  bool have_held_ = false;
  Joints held_{};
  int64_t hold_utime_ = 0;
  int64_t decayed_utime_ = -1;
  int64_t last_command_utime_ = 0;
  int64_t last_command_before_hold_ = 0;
  double max_hold_drift_ = 0.0;
  double max_drift_from_kill_ = 0.0;
  Joints previous_command_{};
  int64_t previous_command_utime_ = 0;
  bool have_previous_command_ = false;
  double max_step_ratio_ = 0.0;
  int64_t max_step_at_ = 0;
  int64_t max_step_dt_ = 0;
  bool count_restart_commands_ = false;
  int restart_commands_ = 0;
  double max_restart_jump_ = 0.0;
};

TEST_F(ControllerKill, DuringHomeTheSimHoldsAndARestartResumesWithoutAJump) {
  ASSERT_NO_FATAL_FAILURE(startSim());
  ASSERT_NO_FATAL_FAILURE(startController());
  // Past the sim's start guard (0.25 s), then HOME: the arm starts at the task's home, far
  // from the LWR home of robots/controller.yaml (A1 0.45 rad away).
  ASSERT_TRUE(waitFor([&] { return bus_->status.utime > 300'000; }, 20.0));
  sendCommand(*lcm_, 1, kitt::teach_command_t::HOME, "");
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == kitt::ttc_status_t::MODE_HOME && speed_ > 0.2; },
                      20.0))
      << "no HOME motion";
  const double speed_before = speed_;
  ASSERT_NO_FATAL_FAILURE(killControllerAndHold());
  last_command_before_hold_ = last_command_utime_;
  checkHold(speed_before);
  // The arm stopped short of home.
  EXPECT_GT(maxDiff(held_, kLwrHome), 0.05);

  ASSERT_NO_FATAL_FAILURE(restartAndCheckResume());
  // The new controller is idle; HOME again runs from where the arm is, to the end.
  sendCommand(*lcm_, 1, kitt::teach_command_t::HOME, "");
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == kitt::ttc_status_t::MODE_HOME; }, 10.0));
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == kitt::ttc_status_t::MODE_IDLE; }, 30.0));
  ASSERT_TRUE(waitFor([&] { return speed_ < 1e-3; }, 10.0));
  EXPECT_LT(maxDiff(take(bus_->status.joint_position_measured), kLwrHome), 1e-3);
  // velocity_scale 0.5 of the velocity limits: every per-cycle step of the resumed motion.
  EXPECT_LE(max_step_ratio_, 0.5 + 1e-6);
  report("HOME");
  EXPECT_LT(max_restart_jump_, 1e-6);
  EXPECT_EQ(restart_commands_, 200);
  EXPECT_TRUE(controller_->stop());
  EXPECT_TRUE(controller_->exitedWith(0)) << controller_->output();
}

TEST_F(ControllerKill, DuringAnExecutionTheSimHoldsAndARestartResumesWithoutAJump) {
  ASSERT_NO_FATAL_FAILURE(startSim());
  ASSERT_NO_FATAL_FAILURE(startController());
  ASSERT_TRUE(waitFor([&] { return bus_->status.utime > 300'000; }, 20.0));
  // The primitive (as the learner would publish it): 0.15 m along y and 0.05 m up from where
  // the flange is, in 3 s.
  const double from[3] = {bus_->ttc.ee_position_measured[0], bus_->ttc.ee_position_measured[1],
                          bus_->ttc.ee_position_measured[2]};
  const double to[3] = {from[0], from[1] + 0.15, from[2] + 0.05};
  const kitt::primitive_t line = linePrimitive("ee", 1, from, to, 3.0, 0.01);
  lcm_->publish(channels::kPrimitive, &line);
  sendCommand(*lcm_, 1, kitt::teach_command_t::EXECUTE, "ee");
  ASSERT_TRUE(waitFor([&] {
    return bus_->ttc.mode == kitt::ttc_status_t::MODE_EXECUTE && bus_->ttc.execution_time > 1.2;
  }, 20.0)) << "no execution";
  const double speed_before = speed_;
  ASSERT_NO_FATAL_FAILURE(killControllerAndHold());
  last_command_before_hold_ = last_command_utime_;
  checkHold(speed_before);

  ASSERT_NO_FATAL_FAILURE(restartAndCheckResume());
  // The restarted controller has no primitive until one is published again (the learner
  // publishes on start and on every new version); then the execution approaches the start
  // from where the arm is and runs to the end.
  lcm_->publish(channels::kPrimitive, &line);
  sendCommand(*lcm_, 1, kitt::teach_command_t::EXECUTE, "ee");
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == kitt::ttc_status_t::MODE_EXECUTE; }, 10.0))
      << controller_->output();
  ASSERT_TRUE(waitFor([&] { return bus_->ttc.mode == kitt::ttc_status_t::MODE_IDLE; }, 30.0));
  double end_error = 0.0;
  for (int d = 0; d < 3; ++d) {
    end_error = std::max(end_error, std::fabs(bus_->ttc.ee_position_measured[d] - to[d]));
  }
  EXPECT_LT(end_error, 2e-3);
  EXPECT_LE(max_step_ratio_, 0.5 + 1e-6);
  report("EXECUTE");
  EXPECT_LT(max_restart_jump_, 1e-6);
  EXPECT_EQ(restart_commands_, 200);
  EXPECT_TRUE(controller_->stop());
  EXPECT_TRUE(controller_->exitedWith(0)) << controller_->output();
}

}  // namespace
}  // namespace kitt::faults
