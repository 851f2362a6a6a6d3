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
#include <string>
#include <vector>

#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller {
namespace {

struct Commands {
  void onCommand(const lcm::ReceiveBuffer*, const std::string&, const kitt::lwr_command_t* m) {
    list.push_back(*m);
  }
  std::vector<kitt::lwr_command_t> list;
};

struct Replay {
  std::vector<kitt::lwr_command_t> logged;
  std::vector<kitt::lwr_command_t> replayed;
  int statuses = 0;
  int teach_commands = 0;
  int primitives = 0;
};

// Feeds the recorded inputs to a ControllerNode built with @p params.
Replay replay(const ControllerParams& params) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  Replay r;
  lcm::LogFile log(test::sourcePath("tests/data/replay/controller.lcmlog"), "r");
  EXPECT_TRUE(log.good()) << "tests/data/replay/controller.lcmlog";
  if (!log.good()) return r;
  lcm::LCM lcm("memq://");
  Controller controller(model, params);
  ControllerNode node(lcm, controller);
  Commands out;
  lcm.subscribe(channels::kLwrCommand, &Commands::onCommand, &out);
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
  // The log covers the session of recorded_session.hpp: the statuses of 0 .. 2.599 s, 5 commands, 1
  // primitive (a truncated or foreign log fails here).
  EXPECT_EQ(r.statuses, 2600);
  EXPECT_EQ(r.teach_commands, 5);
  EXPECT_EQ(r.primitives, 1);
  ASSERT_EQ(r.replayed.size(), r.logged.size());
  const Comparison c = compare(r);
  EXPECT_EQ(c.first_mismatch, SIZE_MAX)
      << "the controller's command #" << c.first_mismatch << " differs from the recorded one "
      << "(max relative difference so far " << c.max_relative << "); if the behaviour is meant "
      << "to change, regenerate the log (tests/data/replay/README.md)";
  RecordProperty("commands", static_cast<int>(r.logged.size()));
  RecordProperty("not_bit_identical", c.inexact);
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
