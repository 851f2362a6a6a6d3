// The FRI path as processes, with a fault burst during a motion: kitt-sim --fri (the KRC and the
// arm, paced by the wall clock at a 4 ms FRI cycle), kitt-fri and kitt-controller over udpm in
// a private network namespace (root), kitt-teach as the operator. While HOME moves the arm,
// SIGUSR1 makes kitt-sim lose 40 % of the datagrams both ways for 0.4 s of robot time: the KRC
// falls back to monitor mode, holds the arm where it is and returns to command mode. The
// controller sees the driver's set-point stay away from its own command (mode HELD) and starts
// again from the measured state; a second `home` is taken, followed by kitt-fri and ends at the
// home pose. Nothing is restarted. The same run with the controller's set-point watch switched
// off (setpoint_hold_time 1000 s) ends with kitt-fri holding (`not_engaged`) and the arm short
// of home: the deadlock the watch removes, and the check above failing without it.
// The FRI cycle is 4 ms, not 1 ms: none of the three processes runs under SCHED_FIFO here, and
// the KRC falls back to monitor mode after 5 cycles without an answer, which a loaded 2-core
// machine reaches by scheduling alone at 1 ms (seen: 8 fallbacks in 25 s beside a build). Such
// a fallback is one more fault the controller must ride through, so the operator's `home` is
// repeated (at most 5 times) while the controller reports a new hold.
// Every wait is a deadline on the bus or on a child's exit, never a sleep.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kitt/harness/bus_monitor.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/test/teach_process.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt {
namespace {

using harness::BusMonitor;
using harness::Child;

// robots/controller.yaml's home; kitt-sim starts at scenarios/robot_task.yaml's (0.45 rad away
// on A1), so HOME moves the arm for about 1.5 s at home_speed 0.3 rad/s.
constexpr double kHome[7] = {0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0};
constexpr int kFriPort = 49938;  // inside the test's own network namespace

// The kitt-teach process fixture (namespace, folder, bus monitor, kitt-teach runs), with
// kitt-fri and kitt-sim --fri instead of the free-running sim, and no learner.
class FriProcess : public teach::test_process::TeachProcess {
 protected:
  FriProcess() { bus_channels_ = BusMonitor::kStatus | BusMonitor::kTtc | BusMonitor::kFriState; }

  void SetUp() override {
    TeachProcess::SetUp();
    if (HasFatalFailure()) return;
    bus_->on_fri_state = [this](const kitt::lwr_fri_state_t& m) { onFriState(m); };
    bus_->on_ttc = [this](const kitt::ttc_status_t& m) { onTtc(m); };
    fri_ = std::make_unique<Child>();
    fri_->start("kitt-fri",
                {test::binDir() + "/kitt-fri", "--lcm-url", url_, "--port",
                 std::to_string(kFriPort)},
                dir_ + "/fri.log", {.lcm_url = url_});
    sim_ = std::make_unique<Child>();
    sim_->start("kitt-sim",
                {test::binDir() + "/kitt-sim", "--lcm-url", url_, "--config",
                 test::sourcePath("scenarios/robot_task.yaml"), "--fri",
                 "127.0.0.1:" + std::to_string(kFriPort), "--fri-cycle", "0.004",
                 "--fri-burst-loss", "0.4", "--fri-burst-for", "0.4"},
                dir_ + "/sim.log", {.lcm_url = url_});
    controller_ = std::make_unique<Child>();
    controller_->start("kitt-controller",
                       {test::binDir() + "/kitt-controller", "--lcm-url", url_},
                       dir_ + "/controller.log", {.lcm_url = url_});
    // Command mode, the driver following the controller's commands.
    ASSERT_TRUE(waitFor([&] { return following() && bus_->ttcs > 0; }, 60.0))
        << "kitt-fri never followed the controller\n" << allLogs();
  }

  void TearDown() override {
    fri_.reset();
    TeachProcess::TearDown();
  }

  // The base's wait, ended early when a process dies.
  bool waitFor(const std::function<bool()>& done, double timeout_s) {
    return harness::waitFor(*lcm_, done, timeout_s, [&] {
      return !fri_->running() || !sim_->running() || !controller_->running();
    });
  }

  bool following() const {
    return bus_->fri_states > 0 &&
           bus_->fri_state.fri_state == kitt::lwr_fri_state_t::FRI_STATE_CMD &&
           !bus_->fri_state.holding;
  }

  // Largest |q_measured - home| over the joints, rad.
  double fromHome() const {
    double d = 0.0;
    for (int j = 0; j < 7; ++j) {
      d = std::max(d, std::fabs(bus_->status.joint_position_measured[static_cast<size_t>(j)] -
                                kHome[j]));
    }
    return d;
  }

  std::string allLogs() { return "--- kitt-fri\n" + fri_->output() + logs(); }

  // kitt-teach WORDS (5 s timeout); its exit code (-1 when it did not end), output in @p out.
  int teach(const std::vector<std::string>& words, std::string* out) {
    const teach::test_process::ToolRun r = TeachProcess::teach(words, 5.0);
    *out = r.output;
    return r.exit_code;
  }

  // HOME moving the arm (with @p require_motion; else at most 5 s of waiting for it), then the
  // burst: returns when the KRC has been in monitor mode and is back in command mode.
  void homeWithABurst(bool require_motion) {
    const double start = fromHome();
    ASSERT_GT(start, 0.3) << "kitt-sim should start away from home";
    std::string out;
    ASSERT_EQ(teach({"home"}, &out), 0) << out;
    const bool moved = waitFor([&] { return fromHome() < start - 0.05; }, require_motion ? 20 : 5);
    if (require_motion) {
      ASSERT_TRUE(moved) << "HOME did not move the arm\n" << allLogs();
      ASSERT_GT(fromHome(), 0.1) << "the burst should come while the arm moves";
    }
    saw_monitor_ = false;
    held_before_burst_ = held_entries_;
    sim_->signal(SIGUSR1);
    ASSERT_TRUE(waitFor([&] { return saw_monitor_; }, 20.0))
        << "the burst did not drop the KRC to monitor mode\n" << allLogs();
    ASSERT_TRUE(waitFor(
        [&] { return bus_->fri_state.fri_state == kitt::lwr_fri_state_t::FRI_STATE_CMD; }, 30.0))
        << "the KRC did not return to command mode\n" << allLogs();
  }

  void onFriState(const kitt::lwr_fri_state_t& m) {
    if (m.fri_state == kitt::lwr_fri_state_t::FRI_STATE_MON) saw_monitor_ = true;
    onFriMode(m);
  }
  void onTtc(const kitt::ttc_status_t& m) {
    if (m.mode != last_mode_) {
      // Entries into HELD, counted in the order of the messages (a reset flag would be set
      // again by the HELD statuses still queued from before a command).
      if (m.mode == kitt::ttc_status_t::MODE_HELD) ++held_entries_;
      modes_ += " " + std::to_string(m.mode) + "@" + std::to_string(m.utime % 100'000'000);
      last_mode_ = m.mode;
    }
  }
  void onFriMode(const kitt::lwr_fri_state_t& m) {
    if (m.fri_state != last_fri_) {
      modes_ += " fri" + std::to_string(m.fri_state) + "@" + std::to_string(m.utime % 100'000'000);
      last_fri_ = m.fri_state;
    }
  }

  std::unique_ptr<Child> fri_;
  bool saw_monitor_ = false;
  int held_entries_ = 0;  // times the controller entered mode HELD
  int held_before_burst_ = 0;
  std::string modes_;  // controller mode and FRI state changes, "mode@utime"
  int last_mode_ = -1;
  int last_fri_ = -1;
};

TEST_F(FriProcess, AfterAFallbackToMonitorModeCommandsAreTakenAndFollowedWithoutARestart) {
  homeWithABurst(true);
  // The controller saw the hold and started again from the measured state; kitt-fri follows.
  ASSERT_TRUE(waitFor([&] { return held_entries_ > held_before_burst_ && following(); }, 30.0))
      << "the driver did not follow again after the fallback (hold reason '"
      << bus_->fri_state.hold_reason << "', controller mode " << int{bus_->ttc.mode} << ")\n"
      << allLogs();
  const double after = fromHome();
  // Home within 1 mrad (the controller's HOME ends on the pose; the position servo settles
  // within a few cycles), kitt-fri following. A new hold (a fallback by load) takes another
  // `home`, as an operator would send it.
  bool home = false;
  int attempts = 0;
  while (!home && attempts < 5) {
    ++attempts;
    ASSERT_TRUE(waitFor([&] { return following(); }, 30.0)) << allLogs();
    std::string out;
    ASSERT_EQ(teach({"home"}, &out), 0) << out << "modes:" << modes_;
    const int held = held_entries_;
    const auto at_home = [&] { return fromHome() < 1e-3 && following(); };
    waitFor([&] { return at_home() || held_entries_ > held; }, 30.0);
    home = at_home();
    if (!home && held_entries_ == held) break;  // neither home nor a new hold: a failure
  }
  std::printf("from home: %.3f rad at the burst's end, %.2g rad at the end after %d home "
              "command(s); kitt-fri hold events %lld, commands far %lld, datagrams lost %lld\n",
              after, fromHome(), attempts, static_cast<long long>(bus_->fri_state.hold_events),
              static_cast<long long>(bus_->fri_state.commands_far),
              static_cast<long long>(bus_->fri_state.datagrams_lost));
  EXPECT_TRUE(home) << "the arm is " << fromHome() << " rad from home, kitt-fri '"
                    << bus_->fri_state.hold_reason << "'\n" << allLogs();
  EXPECT_GT(bus_->fri_state.datagrams_lost, 0);
  EXPECT_TRUE(fri_->running() && sim_->running() && controller_->running()) << allLogs();
}

// The check above fails without the mechanism it is about: with the set-point watch off the
// controller keeps integrating its command while the KRC holds the arm, kitt-fri refuses every
// command as too far from the hold, and `stop` and `home`, though taken, never get the arm home.
TEST_F(FriProcess, WithoutTheSetpointWatchTheDriverStaysHeld) {
  std::string out;
  ASSERT_EQ(teach({"set", "setpoint_hold_time=1000"}, &out), 0) << out;
  homeWithABurst(false);
  // The controller never saw the hold: its HOME runs on, so STOP first.
  ASSERT_EQ(teach({"stop"}, &out), 0) << out;
  ASSERT_EQ(teach({"home"}, &out), 0) << out;
  const bool home = waitFor([&] { return fromHome() < 1e-3 && following(); }, 10.0);
  std::printf("without the watch: %.3f rad from home after 10 s, kitt-fri '%s', commands far "
              "%lld\n",
              fromHome(), bus_->fri_state.hold_reason.c_str(),
              static_cast<long long>(bus_->fri_state.commands_far));
  EXPECT_FALSE(home);
  EXPECT_EQ(held_entries_, 0);
  EXPECT_EQ(bus_->fri_state.hold_reason, "not_engaged");
  EXPECT_GT(bus_->fri_state.commands_far, 0);
}

}  // namespace
}  // namespace kitt
