#pragma once
// The set-up shared by the kitt-teach process tests: kitt-sim (free-running, --rate 1),
// kitt-controller and kitt-learner as child processes over udpm in a private network namespace
// (this test joins it and watches the bus), and kitt-teach run as the operator runs it. Every
// wait is a deadline on something observable (the bus, a child's exit), never a sleep.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "kitt/harness/bus_monitor.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::teach::test_process {

namespace fs = std::filesystem;
using harness::BusMonitor;
using harness::Child;

struct ToolRun {
  int exit_code = -1;
  std::string output;  ///< stdout and stderr
  double wall_s = 0.0;
};

class TeachProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    ASSERT_TRUE(harness::enterPrivateNetwork(&why)) << why;
    // One folder per test case: a later case's SetUp must not remove a failed one's logs.
    dir_ = (fs::temp_directory_path() /
            ("kitt_teach_process_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    lcm_ = std::make_unique<lcm::LCM>(url_);
    ASSERT_TRUE(lcm_->good());
    bus_ = std::make_unique<BusMonitor>(*lcm_, bus_channels_);
  }

  void TearDown() override {
    controller_.reset();
    learner_.reset();
    sim_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  bool waitFor(const std::function<bool()>& done, double timeout_s) {
    return harness::waitFor(*lcm_, done, timeout_s);
  }

  std::string logs() {
    std::string s;
    for (Child* c : {sim_.get(), controller_.get(), learner_.get()}) {
      if (c != nullptr) s += "--- " + c->name() + "\n" + c->output();
    }
    return s;
  }

  void startSim() {
    sim_ = std::make_unique<Child>();
    sim_->start("kitt-sim",
                {test::binDir() + "/kitt-sim", "--lcm-url", url_, "--rate", "1", "--config",
                 test::sourcePath("scenarios/robot_task.yaml")},
                dir_ + "/sim.log", {.lcm_url = url_});
  }

  void startController() {
    controller_ = std::make_unique<Child>();
    controller_->start("kitt-controller",
                       {test::binDir() + "/kitt-controller", "--lcm-url", url_},
                       dir_ + "/controller." + std::to_string(++controller_starts_) + ".log",
                       {.lcm_url = url_});
    const int64_t ttcs = bus_->ttcs;
    ASSERT_TRUE(waitFor([&] { return bus_->ttcs > ttcs; }, 30.0))
        << "no TTC_STATUS from kitt-controller\n" << logs();
  }

  void startLearner() {
    learner_ = std::make_unique<Child>();
    learner_->start("kitt-learner",
                    {test::binDir() + "/kitt-learner", "--lcm-url", url_, "--store",
                     dir_ + "/store"},
                    dir_ + "/learner.log", {.lcm_url = url_});
    const int64_t statuses = bus_->learner_statuses;
    ASSERT_TRUE(waitFor([&] { return bus_->learner_statuses > statuses; }, 30.0))
        << "no LEARNER_STATUS from kitt-learner\n" << logs();
  }

  std::string learnerEvents(size_t from) {
    std::string s = "learner events:\n";
    for (size_t k = from; k < bus_->learner_events.size(); ++k) s += "  " + bus_->learner_events[k] + "\n";
    return s;
  }

  // kitt-teach WORDS with --timeout @p timeout_s; the bus is handled meanwhile.
  ToolRun teach(const std::vector<std::string>& words, double timeout_s) {
    std::vector<std::string> argv = {test::binDir() + "/kitt-teach", "--lcm-url", url_,
                                     "--timeout", std::to_string(timeout_s)};
    argv.insert(argv.end(), words.begin(), words.end());
    Child tool;
    const auto start = std::chrono::steady_clock::now();
    tool.start("kitt-teach", argv, dir_ + "/teach." + std::to_string(++teach_runs_) + ".log",
               {.lcm_url = url_});
    ToolRun r;
    // Its own timeout plus the start-up of a process on a loaded machine.
    if (!waitFor([&] { return !tool.running(); }, timeout_s + 30.0)) {
      r.output = "kitt-teach did not end\n" + tool.output();
      return r;
    }
    r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    r.exit_code = tool.exit().running || tool.exit().signal != 0 ? -1 : tool.exit().exit_code;
    r.output = tool.output();
    return r;
  }

  std::string url_ = harness::kLoopbackUrl;
  /// What the monitor watches (a derived fixture may set it in its constructor): all but the
  /// 1 kHz LWR_STATUS and LWR_COMMAND by default.
  unsigned bus_channels_ = BusMonitor::kAll & ~BusMonitor::kStatus & ~BusMonitor::kCommand;
  std::string dir_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<BusMonitor> bus_;
  std::unique_ptr<Child> sim_;
  std::unique_ptr<Child> controller_;
  std::unique_ptr<Child> learner_;
  int controller_starts_ = 0;
  int teach_runs_ = 0;
};

}  // namespace kitt::teach::test_process
