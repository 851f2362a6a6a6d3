// The controller against recorded behaviour: tests/data/replay/controller.lcmlog was recorded
// at a named commit (tests/data/replay/README.md) by controller_replay_record
// (recorded_session.hpp). Its LWR_STATUS, TEACH_COMMAND and PRIMITIVE events go, in the logged
// order, through the production handlers of a fresh ControllerNode, which must answer every
// status with the logged LWR_COMMAND: same utime, positions bit-identical, or within 1e-9
// relative where another CPU's libm differs in the last bits (counted and shown). A change of
// the controller's behaviour fails here until the log is regenerated on purpose.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"
#include "recorded_session.hpp"

namespace kitt::controller {
namespace {

struct Commands {
  void onCommand(const lcm::ReceiveBuffer*, const std::string&, const kitt::lwr_command_t* m) {
    list.push_back(*m);
  }
  void onTtc(const lcm::ReceiveBuffer*, const std::string&, const kitt::ttc_status_t* m) {
    if (m->desired_stack == kStackIcEe) ++interaction_first;
  }
  std::vector<kitt::lwr_command_t> list;
  int interaction_first = 0;
};

struct Replay {
  std::vector<kitt::lwr_command_t> logged;
  std::vector<kitt::lwr_command_t> replayed;
  int statuses = 0;
  int teach_commands = 0;
  int primitives = 0;
  int interaction_first = 0;  // replayed TTC_STATUS with [T_ic, T_ee] desired
};

const std::string& committedLog() {
  static const std::string path = test::sourcePath("tests/data/replay/controller.lcmlog");
  return path;
}

// Feeds the recorded inputs of @p path to a ControllerNode built with @p params.
Replay replay(const ControllerParams& params, const std::string& path = committedLog()) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  Replay r;
  lcm::LogFile log(path, "r");
  EXPECT_TRUE(log.good()) << path;
  if (!log.good()) return r;
  lcm::LCM lcm("memq://");
  Controller controller(model, params);
  ControllerNode node(lcm, controller);
  Commands out;
  lcm.subscribe(channels::kLwrCommand, &Commands::onCommand, &out);
  lcm.subscribe(channels::kTtcStatus, &Commands::onTtc, &out);
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    if (e->channel == channels::kLwrCommand) {
      kitt::lwr_command_t m;
      EXPECT_EQ(m.decode(e->data, 0, e->datalen), e->datalen);
      r.logged.push_back(m);
      continue;
    }
    if (e->channel != channels::kLwrStatus && e->channel != channels::kPrimitive &&
        e->channel != channels::kTeachCommand) {
      continue;
    }
    r.statuses += e->channel == channels::kLwrStatus ? 1 : 0;
    r.teach_commands += e->channel == channels::kTeachCommand ? 1 : 0;
    r.primitives += e->channel == channels::kPrimitive ? 1 : 0;
    lcm.publish(e->channel, e->data, static_cast<unsigned>(e->datalen));
    while (lcm.handleTimeout(0) > 0) {
    }
  }
  r.replayed = out.list;
  r.interaction_first = out.interaction_first;
  return r;
}

struct Comparison {
  size_t first_mismatch = SIZE_MAX;  // first command outside the tolerance
  int inexact = 0;                   // commands within the tolerance but not bit-identical
  double max_relative = 0.0;
};

Comparison compare(const Replay& r) {
  Comparison c;
  const size_t n = std::min(r.logged.size(), r.replayed.size());
  for (size_t i = 0; i < n; ++i) {
    const kitt::lwr_command_t& a = r.logged[i];
    const kitt::lwr_command_t& b = r.replayed[i];
    bool ok = a.utime == b.utime && a.joint_position.size() == b.joint_position.size() &&
              a.joint_torque.size() == b.joint_torque.size();
    bool exact = ok && a.joint_position == b.joint_position && a.joint_torque == b.joint_torque;
    for (size_t j = 0; ok && !exact && j < a.joint_position.size(); ++j) {
      const double x = a.joint_position[j];
      const double y = b.joint_position[j];
      const double rel = std::abs(x - y) / std::max({std::abs(x), std::abs(y), 1.0});
      c.max_relative = std::max(c.max_relative, rel);
      ok = rel <= 1e-9;
    }
    if (!ok) {
      c.first_mismatch = i;
      return c;
    }
    c.inexact += exact ? 0 : 1;
  }
  if (r.logged.size() != r.replayed.size()) c.first_mismatch = n;
  return c;
}

ControllerParams recordedParams() {
  return loadParams(test::sourcePath("robots/controller.yaml"), 7);
}

TEST(ControllerRecordedBehaviour, AnswersEveryStatusAsRecorded) {
  const Replay r = replay(recordedParams());
  // The log covers the session of recorded_session.hpp: the statuses of 0 .. 2.999 s, 5
  // commands, 1 primitive (a truncated or foreign log fails here).
  EXPECT_EQ(r.statuses, 3000);
  EXPECT_EQ(r.teach_commands, 5);
  EXPECT_EQ(r.primitives, 1);
  ASSERT_EQ(r.replayed.size(), r.logged.size());
  const Comparison c = compare(r);
  EXPECT_EQ(c.first_mismatch, SIZE_MAX)
      << "the controller's command #" << c.first_mismatch << " differs from the recorded one "
      << "(max relative difference so far " << c.max_relative << "); if the behaviour is meant "
      << "to change, regenerate the log (tests/data/replay/README.md)";
  // The push made the controller give the interaction the priority: the log covers it.
  EXPECT_GT(r.interaction_first, 100);
  RecordProperty("commands", static_cast<int>(r.logged.size()));
  RecordProperty("not_bit_identical", c.inexact);
  char max_relative[32];
  std::snprintf(max_relative, sizeof max_relative, "%.3g", c.max_relative);
  RecordProperty("max_relative_difference", max_relative);
}

// The controller is a deterministic function of its inputs: a session recorded now by this
// build replays bit for bit (no tolerance: same build, same libm).
TEST(ControllerRecordedBehaviour, AFreshRecordingReplaysBitForBit) {
  const std::string path = std::string(::testing::TempDir()) + "/controller_fresh.lcmlog";
  replay::recordSession(path);
  const Replay r = replay(recordedParams(), path);
  ASSERT_EQ(r.replayed.size(), r.logged.size());
  ASSERT_GT(r.statuses, 2000);
  const Comparison c = compare(r);
  EXPECT_EQ(c.first_mismatch, SIZE_MAX);
  EXPECT_EQ(c.inexact, 0);
  std::remove(path.c_str());
}

// The comparison sees a small change of behaviour: the same inputs with the end-effector gain
// 1 % higher give other commands.
TEST(ControllerRecordedBehaviour, ComparisonSeesAOnePercentGainChange) {
  ControllerParams params = recordedParams();
  params.k_ee *= 1.01;
  const Replay r = replay(params);
  ASSERT_EQ(r.replayed.size(), r.logged.size());
  EXPECT_NE(compare(r).first_mismatch, SIZE_MAX);
}

}  // namespace
}  // namespace kitt::controller
