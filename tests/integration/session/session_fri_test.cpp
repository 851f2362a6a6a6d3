// kitt-session on the FRI path (--robot fri-sim): kitt-fri publishes LWR_STATUS and takes
// LWR_COMMAND, kitt-sim --fri plays the KRC and the arm toward it, and the session's phases
// (TEACH, STOP, HOME and waits on the controller's mode) run against them on kitt-session's
// lossless relay in a private network namespace (root). The log holds
// kitt-fri's LWR_FRI_STATE in command mode and the arm ends at the controller's home. A scenario
// that waits on the simulated human (SIM_WORLD, the lockstep sim's) is refused with the phase
// named, before anything starts.
//
// The FRI cycle is 10 ms (kitt-session --fri-cycle 0.01), not the default 4 ms: paced by the wall
// clock at 4 ms, a loaded machine (two parallel builds) missed 72 of 15,899 answers, the KRC fell
// back to monitor mode twice, the controller held as it must after a fallback, and the session
// waited for home until its deadline. The emulator's lockstep (kitt-sim --fri --lockstep) does
// not help: it waits for kitt-fri's answer, not the controller's, so kitt-fri answers with stale
// commands and holds. The fallback itself is faults_fri_process_test's subject.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "kitt/core/channels.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt {
namespace {

namespace fs = std::filesystem;

constexpr double kHome[7] = {0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0};  // robots/controller.yaml

constexpr const char* kScenario = R"(name: fri-home
description: teach mode, stop and home on the FRI path
sim: [--config, scenarios/robot_task.yaml]
phases:
  - name: teach mode
    send: [{command: TEACH}]
    until: {controller_mode: TEACH}
    timeout: 60
  - name: stop
    send: [{command: STOP}]
    until: {controller_mode: IDLE, command_taken: controller}
    timeout: 30
  - name: home
    send: [{command: HOME}]
    until: {controller_mode: HOME}
    timeout: 30
  - name: at home
    until: {controller_mode: IDLE}
    timeout: 60
)";

std::string readFile(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class SessionFri : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(::geteuid(), 0) << "kitt-session --netns needs root";
    dir_ = fs::temp_directory_path() /
           ("kitt_session_fri_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }
  // kitt-session --netns --relay --robot fri-sim SCENARIOS; its exit code, output in out.
  int session(const std::string& scenarios, std::string& out) {
    const fs::path log = dir_ / "session.out";
    const std::string cmd = test::binDir() + "/kitt-session --netns --relay --robot fri-sim --fri-cycle 0.01 " +
                            "--run-dir " + (dir_ / "run").string() + " " + scenarios + " > " +
                            log.string() + " 2>&1";
    const int rc = std::system(cmd.c_str());
    out = readFile(log);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  fs::path dir_;
};

TEST_F(SessionFri, PhasesRunAgainstKittFriAndEndAtHome) {
  const fs::path scenario = dir_ / "fri-home.yaml";
  std::ofstream(scenario) << kScenario;
  std::string out;
  ASSERT_EQ(session(scenario.string(), out), 0) << out;
  std::printf("%s", out.c_str());

  lcm::LogFile log((dir_ / "run" / "fri-home.lcmlog").string(), "r");
  ASSERT_TRUE(log.good()) << out;
  int64_t fri_states = 0;
  int64_t fri_command_mode = 0;
  int64_t statuses = 0;
  int64_t home_ttcs = 0;
  kitt::lwr_status_t last;
  for (const lcm::LogEvent* ev = log.readNextEvent(); ev != nullptr; ev = log.readNextEvent()) {
    if (ev->channel == channels::kLwrFriState) {
      kitt::lwr_fri_state_t m;
      ASSERT_GE(m.decode(ev->data, 0, ev->datalen), 0);
      ++fri_states;
      if (m.fri_state == kitt::lwr_fri_state_t::FRI_STATE_CMD) ++fri_command_mode;
    } else if (ev->channel == channels::kLwrStatus) {
      ASSERT_GE(last.decode(ev->data, 0, ev->datalen), 0);
      ++statuses;
    } else if (ev->channel == channels::kTtcStatus) {
      kitt::ttc_status_t m;
      ASSERT_GE(m.decode(ev->data, 0, ev->datalen), 0);
      if (m.mode == kitt::ttc_status_t::MODE_HOME) ++home_ttcs;
    }
  }
  double from_home = 0.0;
  for (int j = 0; j < 7; ++j) {
    from_home = std::max(
        from_home, std::fabs(last.joint_position_measured[static_cast<size_t>(j)] - kHome[j]));
  }
  std::printf("LWR_FRI_STATE %lld (%lld in command mode), LWR_STATUS %lld, TTC_STATUS in HOME "
              "%lld; last status %.2g rad from home\n",
              static_cast<long long>(fri_states), static_cast<long long>(fri_command_mode),
              static_cast<long long>(statuses), static_cast<long long>(home_ttcs), from_home);
  // kitt-fri drove the session (only it publishes LWR_FRI_STATE with --fri; the lockstep sim
  // would publish it too, but never with kitt-fri's host-clock utime, checked below).
  EXPECT_GT(fri_command_mode, 0);
  EXPECT_GT(last.utime, 1'000'000'000'000'000);  // host clock (µs since 1970), not sim time
  // HOME lasts at least home_min_time (1 s): 250 statuses at kitt-session's 4 ms FRI cycle.
  EXPECT_GT(home_ttcs, 250);
  EXPECT_LT(from_home, 4e-5);  // measured 1.8-2.0e-5 rad in 10 runs
}

TEST_F(SessionFri, AScenarioWithTheSimulatedHumanIsRefusedNamingThePhase) {
  std::string out;
  EXPECT_EQ(session(test::sourcePath("scenarios/batch.yaml"), out), 2) << out;
  EXPECT_NE(out.find("phase 'demonstration 1' waits on the simulated human (human_idle, "
                     "SIM_WORLD)"),
            std::string::npos)
      << out;
  EXPECT_FALSE(fs::exists(dir_ / "run" / "batch.lcmlog")) << out;
}

}  // namespace
}  // namespace kitt
