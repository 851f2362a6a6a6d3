// Replay: a session of kitt-sim + kitt-controller (lockstep, memq, an execution with a push) is
// logged to an .lcmlog; the log's LWR_STATUS, PRIMITIVE and TEACH_COMMAND events are then fed
// through lcm::LogFile to a fresh ControllerNode, which must reproduce every logged LWR_COMMAND
// exactly (same utime, bit-identical positions): the controller is a deterministic function of
// its inputs, and replay drives the production handlers.

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "kitt/test/fake_plant.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller {
namespace {

// Copies every message of the bus into a log file.
struct Recorder {
  explicit Recorder(const std::string& path) : log(path, "w") {}
  void onAny(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    lcm::LogEvent e{};
    e.eventnum = n++;
    e.timestamp = n;
    e.channel = channel;
    e.datalen = static_cast<int32_t>(rbuf->data_size);
    e.data = rbuf->data;
    log.writeEvent(&e);
  }
  lcm::LogFile log;
  int64_t n = 0;
};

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

core::JointVector home() {
  core::JointVector q(7);
  q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  return q;
}

TEST(ControllerReplay, ReproducesTheLoggedCommandsExactly) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  const ControllerParams params = loadParams(test::sourcePath("robots/controller.yaml"), 7);
  const std::string path = std::string(::testing::TempDir()) + "/controller_replay.lcmlog";
  {
    lcm::LCM lcm("memq://");
    sim::Simulator sim(model, home());
    sim::SimNodeConfig cfg;
    cfg.lockstep = true;
    cfg.log_rejections = false;
    sim::SimNode sim_node(lcm, sim, cfg);
    Controller controller(model, params);
    ControllerNode node(lcm, controller);
    Recorder recorder(path);
    ASSERT_TRUE(recorder.log.good());
    lcm.subscribe(".*", &Recorder::onAny, &recorder);
    auto runUntil = [&](int64_t t_us) {
      for (int i = 0; i < 100000 && sim.utime() < t_us; ++i) sim_node.spinOnce(50);
    };
    runUntil(300000);
    const core::Vector3 a = sim.output().X_WT.translation();
    const kitt::primitive_t p = testing::linePrimitive(a, a + core::Vector3(0.0, 0.08, -0.04), 1.5);
    lcm.publish(channels::kPrimitive, &p);
    const kitt::teach_command_t c = testing::command(kitt::teach_command_t::EXECUTE, 1);
    lcm.publish(channels::kTeachCommand, &c);
    runUntil(800000);
    kitt::sim_push_t push{};
    push.link = "link_7";
    push.force[1] = -25.0;
    push.duration = 0.5;
    lcm.publish(channels::kSimPush, &push);
    runUntil(2000000);
  }

  lcm::LogFile log(path, "r");
  ASSERT_TRUE(log.good());
  lcm::LCM lcm("memq://");
  Controller controller(model, params);
  ControllerNode node(lcm, controller);
  Commands replayed;
  lcm.subscribe(channels::kLwrCommand, &Commands::onCommand, &replayed);
  lcm.subscribe(channels::kTtcStatus, &Commands::onTtc, &replayed);
  std::vector<kitt::lwr_command_t> logged;
  int statuses = 0;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    if (e->channel == channels::kLwrCommand) {
      kitt::lwr_command_t m;
      ASSERT_GE(m.decode(e->data, 0, e->datalen), 0);
      logged.push_back(m);
    } else if (e->channel == channels::kLwrStatus || e->channel == channels::kPrimitive ||
               e->channel == channels::kTeachCommand) {
      statuses += e->channel == channels::kLwrStatus ? 1 : 0;
      lcm.publish(e->channel, e->data, static_cast<unsigned>(e->datalen));
      while (lcm.handleTimeout(0) > 0) {
      }
    }
  }
  ASSERT_GT(statuses, 1900);
  ASSERT_EQ(replayed.list.size(), logged.size());
  for (size_t i = 0; i < logged.size(); ++i) {
    ASSERT_EQ(replayed.list[i].utime, logged[i].utime) << i;
    ASSERT_EQ(replayed.list[i].joint_position, logged[i].joint_position) << "command " << i;
  }
  // The push made the controller give the interaction the priority: the replay covered it.
  EXPECT_GT(replayed.interaction_first, 100);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace kitt::controller
