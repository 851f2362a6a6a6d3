// docs/real-robot.md's first-run runbook, steps 4-10, walked against kitt-krc-emulator in the
// KRC's place: kitt-krc-emulator (free-running, 4 ms cycle), kitt-fri and kitt-controller as
// processes over UDP and udpm in a private network namespace (root), this test watching the
// bus as the operator watches `./kitt spy`. Each step's check is the runbook's:
//   4 monitor mode first: MON, quality PERFECT, friStart never requested;
//   6 Ctrl-C on kitt-fri: exit 0;
//   7 command mode without a controller: CMD, drives on, holding (no_fresh_command), the
//     set-point still;
//   8 the controller: following;
//   9 the controller stopped: holding again (hold_events), the set-point still;
//  10 kitt-fri --strategy 30: the KRL program switched to 30 through monitor mode, command mode
//     at the hold stiffness (1000 Nm/rad), and Ctrl-C leaves command mode cleanly.
// The 4 ms cycle, as faults_fri_process_test: none of the processes runs under SCHED_FIFO here.
// Every wait is a deadline on the bus or on a child's exit, never a sleep.

#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "kitt/harness/bus_monitor.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/test/teach_process.hpp"

namespace kitt {
namespace {

using harness::BusMonitor;
using harness::Child;
using F = kitt::lwr_fri_state_t;

constexpr int kFriPort = 49938;  // inside the test's own network namespace

class Runbook : public teach::test_process::TeachProcess {
 protected:
  Runbook() { bus_channels_ = BusMonitor::kStatus | BusMonitor::kFriState | BusMonitor::kTtc; }

  void SetUp() override {
    TeachProcess::SetUp();
    if (HasFatalFailure()) return;
    bus_->on_fri_state = [this](const F& m) { max_request_ = std::max(max_request_, m.krl_request); };
  }
  void TearDown() override {
    fri_.reset();
    krc_.reset();
    TeachProcess::TearDown();
  }

  void startFri(const std::vector<std::string>& extra) {
    std::vector<std::string> argv = {test::binDir() + "/kitt-fri", "--lcm-url", url_,
                                     "--bind", "127.0.0.1", "--port", std::to_string(kFriPort)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    fri_ = std::make_unique<Child>();
    fri_->start("kitt-fri", argv, dir_ + "/fri" + std::to_string(++fri_runs_) + ".log",
                {.lcm_url = url_});
  }
  void startKrc() {
    krc_ = std::make_unique<Child>();
    krc_->start("kitt-krc-emulator",
                {test::binDir() + "/kitt-krc-emulator", "--remote",
                 "127.0.0.1:" + std::to_string(kFriPort), "--cycle-ms", "4", "--duration", "0"},
                dir_ + "/krc.log", {.lcm_url = url_});
  }
  // Ctrl-C on kitt-fri (runbook step 6): exit 0 within 5 s.
  void stopFri() {
    fri_->signal(SIGINT);
    ASSERT_TRUE(fri_->waitExit(5.0)) << allLogs();
    EXPECT_TRUE(fri_->exitedWith(0)) << fri_->describeExit() << "\n" << allLogs();
  }
  bool waitFor(const std::function<bool()>& done, double timeout_s) {
    return harness::waitFor(*lcm_, done, timeout_s, [&] { return !krc_->running(); });
  }
  const F& fri() const { return bus_->fri_state; }
  std::vector<double> setpoint() const { return bus_->status.joint_position_commanded; }
  // Largest change of the set-point over @p seconds of waiting on the bus.
  double setpointMotion(double seconds) {
    const std::vector<double> before = setpoint();
    double moved = 0.0;
    waitFor([&] {
      const std::vector<double> now = setpoint();
      for (size_t j = 0; j < now.size() && j < before.size(); ++j) {
        moved = std::max(moved, std::fabs(now[j] - before[j]));
      }
      return false;
    }, seconds);
    return moved;
  }
  std::string allLogs() {
    std::string s = logs();
    for (Child* c : {krc_.get(), fri_.get()}) {
      if (c != nullptr) s += "--- " + c->name() + "\n" + c->output();
    }
    return s;
  }

  std::unique_ptr<Child> krc_;
  std::unique_ptr<Child> fri_;
  int fri_runs_ = 0;
  int32_t max_request_ = 0;
};

TEST_F(Runbook, StepsFourToTenAgainstTheKrcEmulator) {
  // 4. Monitor mode first.
  startFri({"--monitor-only"});
  startKrc();
  ASSERT_TRUE(waitFor([&] {
    return bus_->fri_states > 0 && fri().fri_state == F::FRI_STATE_MON &&
           fri().quality == F::QUALITY_PERFECT;
  }, 30.0)) << "no perfect monitor mode\n" << allLogs();
  waitFor([] { return false; }, 1.0);
  EXPECT_EQ(fri().fri_state, F::FRI_STATE_MON) << "monitor-only stays in monitor mode";
  EXPECT_EQ(fri().hold_reason, "not_command_mode");
  EXPECT_EQ(max_request_, 0) << "monitor-only never asks for friStart";
  // 6. Ctrl-C on kitt-fri.
  stopFri();
  // 7. Command mode without a controller: holding, the robot still; the step limit from the
  // robot configuration's cell limits (limits.velocity_scale 0.2).
  const std::string cell = dir_ + "/cell.yaml";
  {
    std::ofstream out(cell);
    out << "urdf: " << test::lwrUrdfPath()
        << "\nbase_link: link_0\ntip_link: link_7\nhome: [0, 0.85, 0, -1.6, 0, 0.7, 0]\n"
           "limits: {velocity_scale: 0.2}\n";
  }
  startFri({"--config", cell});
  ASSERT_TRUE(waitFor([&] {
    return fri().fri_state == F::FRI_STATE_CMD && fri().drive_power == 127 &&
           fri().hold_reason == "no_fresh_command";
  }, 30.0)) << "no command mode\n" << allLogs();
  EXPECT_TRUE(fri().holding);
  // 0.2 x the smallest velocity limit (A1, A2: 110 deg/s) x the 4 ms cycle.
  EXPECT_NEAR(fri().max_step, 0.2 * 1.919862177 * 0.004, 1e-9);
  EXPECT_LT(setpointMotion(1.0), 1e-6) << "the set-point moved without a controller";
  // 8. The controller: followed.
  startController();
  ASSERT_TRUE(waitFor([&] { return fri().hold_reason == "following" && fri().commands_accepted > 0; },
                      30.0)) << "kitt-fri does not follow the controller\n" << allLogs();
  // 9. The controller stopped: kitt-fri holds where the arm is.
  const int64_t holds_before = fri().hold_events;
  ASSERT_TRUE(controller_->stop(5.0));
  ASSERT_TRUE(waitFor([&] {
    return fri().hold_reason == "no_fresh_command" && fri().hold_events > holds_before;
  }, 20.0)) << "no hold after the controller stopped\n" << allLogs();
  EXPECT_LT(setpointMotion(0.5), 1e-6) << "the set-point moved while holding";
  // 10. Joint impedance: kitt-fri restarted with --strategy 30.
  stopFri();
  ASSERT_TRUE(waitFor([&] { return fri().fri_state == F::FRI_STATE_MON; }, 10.0));
  startFri({"--config", cell, "--strategy", "30"});
  ASSERT_TRUE(waitFor([&] {
    return fri().fri_state == F::FRI_STATE_CMD && fri().krl_strategy == 30 &&
           fri().control_mode == F::CONTROL_JNT_IMP && fri().hold_reason == "no_fresh_command";
  }, 30.0)) << "no command mode in strategy 30\n" << allLogs();
  EXPECT_EQ(fri().desired_strategy, 30);
  EXPECT_EQ(fri().stiffness_min, 1000.0) << "the hold impedance, not limp";
  EXPECT_EQ(fri().stiffness_max, 1000.0);
  stopFri();
  // Its last LWR_FRI_STATE, already on the bus when it exited, reads monitor mode.
  EXPECT_TRUE(waitFor([&] { return fri().fri_state == F::FRI_STATE_MON; }, 2.0))
      << "kitt-fri exited in command mode\n" << allLogs();
  EXPECT_TRUE(krc_->running());
  // The emulated KRC saw no interpolation or command error (its summary comes at its exit).
  krc_->signal(SIGINT);
  ASSERT_TRUE(krc_->waitExit(5.0));
  const std::string summary = krc_->output();
  EXPECT_NE(summary.find("interpolation_errors 0 command_errors 0"), std::string::npos) << summary;
  EXPECT_NE(summary.find("strategy 30 strategy_changes 1"), std::string::npos) << summary;
}

}  // namespace
}  // namespace kitt
