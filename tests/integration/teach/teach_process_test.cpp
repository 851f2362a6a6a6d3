// kitt-teach against the real processes: kitt-sim (free-running, --rate 1), kitt-controller and
// kitt-learner over udpm in a private network namespace (this test joins it to watch the bus),
// kitt-teach run as the operator would run it:
//  - `status` names the controller and the learner (and the simulator);
//  - `kitt-teach session` with its lines from a pipe shows a status line, the refusal of
//    `execute no_such_primitive`, a usage error, and sends STOP when its input ends;
//  - `execute no_such_primitive` exits 3 and names the primitive;
//  - `home` is taken (exit 0);
//  - `fit ee` (five batch demonstrations on the bus, as the controller would send them) is taken
//    and `primitives` lists ee v1;
//  - after kill -9 of the controller, `stop` exits 4 (no reply within its timeout);
//  - after restarting it (it asks the learner for the primitives: PRIMITIVE_REQUEST), `stop`,
//    `home`, `stop` and `execute ee` of the version fitted before the kill are taken.
// Every wait is a deadline on something observable (the bus, the child's exit), never a sleep.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fault_support.hpp"
#include "kitt/test/teach_process.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/harness/bus_monitor.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::teach {
namespace {

using test_process::TeachProcess;
using test_process::ToolRun;

TEST_F(TeachProcess, StatusRefusalHomeFitNoReplyFromAKilledControllerAndARestart) {
  ASSERT_NO_FATAL_FAILURE(startSim());
  ASSERT_NO_FATAL_FAILURE(startController());
  ASSERT_NO_FATAL_FAILURE(startLearner());

  const ToolRun status = teach({"status"}, 5.0);
  EXPECT_EQ(status.exit_code, 0) << status.output;
  EXPECT_NE(status.output.find("controller: mode IDLE"), std::string::npos) << status.output;
  EXPECT_NE(status.output.find("learner: idle; primitives none"), std::string::npos)
      << status.output;
  EXPECT_NE(status.output.find("simulator: FRI"), std::string::npos) << status.output;

  // The console, its lines from a pipe: a status line, the refusal, and STOP when it leaves.
  const harness::CommandResult session = harness::runCommand(
      "printf 'execute no_such_primitive\\nbogus words\\n' | " + test::binDir() +
      "/kitt-teach --lcm-url '" + url_ + "' --timeout 5 session 2>&1");
  std::printf("kitt-teach session:\n%s", session.output.c_str());
  EXPECT_EQ(session.exit_code, 0) << session.output;
  EXPECT_NE(session.output.find("[controller IDLE"), std::string::npos) << session.output;
  EXPECT_NE(session.output.find("controller refused EXECUTE: unknown primitive 'no_such_primitive'"),
            std::string::npos)
      << session.output;
  EXPECT_NE(session.output.find("unknown command 'bogus'"), std::string::npos) << session.output;
  EXPECT_NE(session.output.find("leaving: STOP taken"), std::string::npos) << session.output;

  const ToolRun refused = teach({"execute", "no_such_primitive"}, 5.0);
  EXPECT_EQ(refused.exit_code, 3) << refused.output;
  EXPECT_NE(refused.output.find("controller refused EXECUTE: unknown primitive 'no_such_primitive'"),
            std::string::npos)
      << refused.output;

  const ToolRun home = teach({"home"}, 5.0);
  EXPECT_EQ(home.exit_code, 0) << home.output;
  EXPECT_NE(home.output.find("controller took HOME"), std::string::npos) << home.output;
  EXPECT_TRUE(waitFor([&] { return bus_->ttc.mode == kitt::ttc_status_t::MODE_HOME; }, 10.0))
      << "HOME taken but the controller is not homing\n" << logs();

  // Five batch demonstrations of "ee" from the flange (resent until the learner stored all five:
  // udpm may drop one; a repeated id is ignored), then FIT with kitt-teach.
  const double start[3] = {bus_->ttc.ee_position_measured[0], bus_->ttc.ee_position_measured[1],
                           bus_->ttc.ee_position_measured[2]};
  auto stored = [&] {
    for (const auto& p : bus_->learner.primitives) {
      if (p.name == "ee") return p.num_demonstrations;
    }
    return 0;
  };
  for (int attempt = 0; attempt < 5 && stored() < 5; ++attempt) {
    for (int k = 0; k < 5; ++k) {
      const kitt::demonstration_t d =
          faults::batchDemonstration("ee-batch-" + std::to_string(k), k, 300, start);
      lcm_->publish(channels::kDemonstration, &d);
    }
    waitFor([&] { return stored() >= 5; }, 5.0);
  }
  ASSERT_EQ(stored(), 5) << logs();
  const ToolRun fit = teach({"fit", "ee"}, 5.0);
  EXPECT_EQ(fit.exit_code, 0) << fit.output;
  EXPECT_NE(fit.output.find("learner took FIT: fit ee queued"), std::string::npos) << fit.output;
  auto published = [&](size_t from) {
    for (size_t k = from; k < bus_->primitives.size(); ++k) {
      if (bus_->primitives[k].name == "ee" && bus_->primitives[k].version == 1) return true;
    }
    return false;
  };
  // Fitted: the PRIMITIVE, or LEARNER_STATUS listing ee v1 (this test's udpm monitor may miss
  // the one PRIMITIVE message under load).
  auto fitted = [&] {
    for (const auto& p : bus_->learner.primitives) {
      if (p.name == "ee" && p.version >= 1) return true;
    }
    return published(0);
  };
  ASSERT_TRUE(waitFor(fitted, 60.0)) << "no ee v1\n" << learnerEvents(0) << logs();
  const ToolRun primitives = teach({"primitives"}, 5.0);
  EXPECT_EQ(primitives.exit_code, 0) << primitives.output;
  EXPECT_NE(primitives.output.find("ee v1: 5 demonstrations, queue 0"), std::string::npos)
      << primitives.output;

  controller_->kill9();
  ASSERT_FALSE(controller_->running());
  const ToolRun stop = teach({"stop"}, 1.0);
  EXPECT_EQ(stop.exit_code, 4) << stop.output;
  EXPECT_NE(stop.output.find("no reply from controller to STOP within 1 s"), std::string::npos)
      << stop.output;
  // It gave up at its deadline (1 s), not much later (process start-up on a loaded machine).
  EXPECT_GE(stop.wall_s, 1.0);
  EXPECT_LT(stop.wall_s, 1.0 + 10.0);
  EXPECT_TRUE(sim_->running()) << logs();
  EXPECT_TRUE(learner_->running()) << logs();

  // Restarted: it asks for the primitives and the learner republishes ee v1. Seen on the bus by
  // the learner's event or the PRIMITIVE itself (this monitor, over udpm, may miss one of them).
  const size_t primitives_before = bus_->primitives.size();
  const size_t events_before = bus_->learner_events.size();
  auto republished = [&] {
    for (size_t k = events_before; k < bus_->learner_events.size(); ++k) {
      if (bus_->learner_events[k].find("republishing ee for controller") != std::string::npos) {
        return true;
      }
    }
    return published(primitives_before);
  };
  ASSERT_NO_FATAL_FAILURE(startController());
  ASSERT_TRUE(waitFor(republished, 20.0))
      << "ee v1 not republished for the restarted controller\n" << learnerEvents(events_before)
      << logs();
  for (const char* word : {"stop", "home", "stop"}) {
    const ToolRun r = teach({word}, 5.0);
    EXPECT_EQ(r.exit_code, 0) << word << ": " << r.output;
  }
  // EXECUTE of the version fitted before the kill. Should the restarted controller have lost the
  // republished PRIMITIVE on udpm, it asks again at the next LEARNER_STATUS (1 Hz): the operator
  // may then have to repeat it once, after a second.
  ToolRun execute = teach({"execute", "ee"}, 5.0);
  int execute_retries = 0;
  for (int attempt = 0; attempt < 3 && execute.exit_code == 3 &&
                        execute.output.find("no version of primitive 'ee' received yet") !=
                            std::string::npos;
       ++attempt) {
    const int64_t statuses = bus_->learner_statuses;
    waitFor([&] { return bus_->learner_statuses >= statuses + 2; }, 5.0);
    execute = teach({"execute", "ee"}, 5.0);
    ++execute_retries;
  }
  EXPECT_EQ(execute.exit_code, 0) << execute.output << learnerEvents(events_before);
  EXPECT_NE(execute.output.find("controller took EXECUTE: executing ee v1"), std::string::npos)
      << execute.output;
  RecordProperty("execute_retries", execute_retries);
  std::printf("execute after the restart: %d repetitions\n", execute_retries);
  EXPECT_TRUE(waitFor([&] { return bus_->ttc.mode == kitt::ttc_status_t::MODE_EXECUTE; }, 10.0))
      << logs();
}

}  // namespace
}  // namespace kitt::teach
