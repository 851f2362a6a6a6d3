// The whole teaching loop on a second 7-joint arm under Drake's channel names: kitt-sim's node
// (lockstep), kitt-controller's node and kitt-learner's node in one process on one memq:// bus,
// robots/test_arm7.urdf (links base, l1..l7, tool: none of the LWR's names), the arm's channels
// IIWA_STATUS / IIWA_COMMAND (drake-iiwa-driver's; lwr_status_t and lwr_command_t carry
// lcmt_iiwa_status's and lcmt_iiwa_command's fingerprints). Three demonstrations by a hand on
// the flange (SIM_PUSH), FIT, EXECUTE: the learned motion ends where the demonstrations did,
// and nothing is ever published on LWR_STATUS or LWR_COMMAND.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include "kitt/config/robot_config.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/learner/learner_node.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/test/fake_plant.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt {
namespace {

namespace fs = std::filesystem;

channels::ArmChannels iiwaChannels() {
  channels::ArmChannels c;
  c.status = "IIWA_STATUS";
  c.command = "IIWA_COMMAND";
  return c;
}

int64_t wallMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct Counts {
  int64_t lwr_status = 0, lwr_command = 0, iiwa_status = 0, iiwa_command = 0;
  kitt::ttc_status_t ttc;
  int demos = 0;
  int primitives = 0;
  core::Vector3 demo_end = core::Vector3::Zero();
  void onLwrStatus(const lcm::ReceiveBuffer*, const std::string&) { ++lwr_status; }
  void onLwrCommand(const lcm::ReceiveBuffer*, const std::string&) { ++lwr_command; }
  void onIiwaStatus(const lcm::ReceiveBuffer*, const std::string&) { ++iiwa_status; }
  void onIiwaCommand(const lcm::ReceiveBuffer*, const std::string&) { ++iiwa_command; }
  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    ttc.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size));
  }
  void onDemo(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    kitt::demonstration_t d;
    if (d.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    const auto last = static_cast<size_t>(d.num_samples - 1);
    demo_end += core::Vector3(d.position[last][0], d.position[last][1], d.position[last][2]);
    ++demos;
  }
  void onPrimitive(const lcm::ReceiveBuffer*, const std::string&) { ++primitives; }
};

class OtherArmLoop : public ::testing::Test {
 protected:
  OtherArmLoop()
      : robot_(config::loadRobotConfig(test::sourcePath("robots/test_arm7.yaml"))),
        model_(core::KinematicModel::fromUrdfFile(robot_.urdf, robot_.base_link, robot_.tip_link)),
        lcm_("memq://"),
        sim_(model_, home()),
        sim_node_(lcm_, sim_, simConfig()),
        controller_(model_, controller::loadParams(test::sourcePath("robots/controller.yaml"),
                                                   model_.numJoints())),
        node_(lcm_, controller_, controller::ControllerNodeConfig{.channels = iiwaChannels()}) {
    store_ = fs::temp_directory_path() / ("kitt_other_arm_" + std::to_string(::getpid()));
    fs::remove_all(store_);
    learner::LearnerNodeConfig lc;
    lc.store = store_;
    lc.status_channel = "IIWA_STATUS";
    learner_ = std::make_unique<learner::LearnerNode>(lcm_, lc);
    lcm_.subscribe(channels::kLwrStatus, &Counts::onLwrStatus, &counts_);
    lcm_.subscribe(channels::kLwrCommand, &Counts::onLwrCommand, &counts_);
    lcm_.subscribe("IIWA_STATUS", &Counts::onIiwaStatus, &counts_);
    lcm_.subscribe("IIWA_COMMAND", &Counts::onIiwaCommand, &counts_);
    lcm_.subscribe(channels::kTtcStatus, &Counts::onTtc, &counts_);
    lcm_.subscribe(channels::kDemonstration, &Counts::onDemo, &counts_);
    lcm_.subscribe(channels::kPrimitive, &Counts::onPrimitive, &counts_);
  }
  ~OtherArmLoop() override {
    learner_.reset();
    fs::remove_all(store_);
  }

  core::JointVector home() const {
    core::JointVector q(model_.numJoints());
    for (int j = 0; j < model_.numJoints(); ++j) q(j) = robot_.home[static_cast<size_t>(j)];
    return q;
  }
  static sim::SimNodeConfig simConfig() {
    sim::SimNodeConfig c;
    c.lockstep = true;
    c.lockstep_timeout = 1.0;
    c.log_rejections = false;
    c.channels = iiwaChannels();
    return c;
  }
  // Steps the lockstep loop for @p seconds of simulated time (the learner polled meanwhile).
  // A wall-clock deadline of 30 s ends it (a lockstep sim without a commander waits out its
  // 1 s timeout every step).
  void run(double seconds) {
    const int64_t until = sim_.utime() + std::llround(seconds * 1e6);
    const int64_t deadline = wallMicros() + 30'000'000;
    while (sim_.utime() < until && wallMicros() < deadline) {
      sim_node_.spinOnce(50);
      learner_->poll(wallMicros());
    }
    ASSERT_GE(sim_.utime(), until) << "the loop stalled (no commander on the status?)";
  }
  // Steps until @p done (the learner works on its own thread: a wall-clock deadline).
  template <typename Pred>
  bool runUntil(Pred done, double wall_seconds) {
    const int64_t deadline = wallMicros() + std::llround(wall_seconds * 1e6);
    while (wallMicros() < deadline) {
      sim_node_.spinOnce(50);
      learner_->poll(wallMicros());
      if (done()) return true;
    }
    return false;
  }
  void send(int8_t kind, const std::string& primitive = "ee") {
    const kitt::teach_command_t c = controller::testing::command(kind, ++sequence_, primitive);
    lcm_.publish(channels::kTeachCommand, &c);
  }
  void push(const core::Vector3& f, double duration) {
    kitt::sim_push_t m{};
    m.link = "l7";
    for (int i = 0; i < 3; ++i) {
      m.point[i] = 0.0;
      m.force[i] = f(i);
    }
    m.duration = duration;
    lcm_.publish(channels::kSimPush, &m);
  }
  core::Vector3 flange() { return sim_.output().X_WT.translation(); }

  config::RobotConfig robot_;
  core::KinematicModel model_;
  lcm::LCM lcm_;
  sim::Simulator sim_;
  sim::SimNode sim_node_;
  controller::Controller controller_;
  controller::ControllerNode node_;
  std::unique_ptr<learner::LearnerNode> learner_;
  fs::path store_;
  Counts counts_;
  int32_t sequence_ = 0;
};

TEST_F(OtherArmLoop, TeachFitAndExecuteUnderIiwaChannelNames) {
  ASSERT_EQ(model_.tipLinkName(), "tool");
  ASSERT_EQ(model_.numJoints(), 7);
  run(0.5);  // past the sim's start-up guard
  const core::Vector3 start = flange();
  using T = kitt::teach_command_t;
  for (int k = 0; k < 3; ++k) {
    send(T::TEACH);
    ASSERT_TRUE(runUntil([&] {
      return counts_.ttc.mode == kitt::ttc_status_t::MODE_TEACH && !counts_.ttc.taring;
    }, 30.0)) << "no teach mode";
    send(T::RECORD_START);
    run(0.2);
    // The hand: 20 N along +y for 1 s, then the arm rests.
    push(core::Vector3(0.0, 20.0, 0.0), 1.0);
    run(1.5);
    send(T::RECORD_STOP);
    ASSERT_TRUE(runUntil([&] { return counts_.demos == k + 1; }, 30.0)) << "demonstration " << k;
    // Back to where the demonstrations start: the hand pushes back.
    push(core::Vector3(0.0, -20.0, 0.0), 1.0);
    run(1.5);
    send(T::STOP, "");
    run(0.3);
  }
  const core::Vector3 demo_end = counts_.demo_end / 3.0;
  std::printf("demonstrations: start (%.3f %.3f %.3f), mean end (%.3f %.3f %.3f) m\n", start(0),
              start(1), start(2), demo_end(0), demo_end(1), demo_end(2));
  ASSERT_GT((demo_end - start).norm(), 0.05) << "the hand moved the arm";
  send(T::FIT);
  ASSERT_TRUE(runUntil([&] { return counts_.primitives > 0; }, 60.0)) << "no primitive";
  run(0.2);
  const core::Vector3 before_execute = flange();
  send(T::EXECUTE);
  ASSERT_TRUE(runUntil([&] { return counts_.ttc.mode == kitt::ttc_status_t::MODE_EXECUTE; }, 30.0));
  ASSERT_TRUE(runUntil([&] { return counts_.ttc.mode == kitt::ttc_status_t::MODE_IDLE; }, 60.0)) << "no end";
  const double reach = (flange() - demo_end).norm();
  const double travel = (flange() - before_execute).norm();
  std::printf("executed: %.1f mm from where it started, ends %.3f mm from the demonstrations' "
              "mean end\n", travel * 1e3, reach * 1e3);
  EXPECT_NEAR(travel, (demo_end - start).norm(), 0.05 * (demo_end - start).norm());
  EXPECT_LT(reach, 1e-3);
  EXPECT_EQ(counts_.lwr_status, 0);
  EXPECT_EQ(counts_.lwr_command, 0);
  EXPECT_GT(counts_.iiwa_status, 5000);
  EXPECT_GE(counts_.iiwa_command, counts_.iiwa_status - 2);
}

TEST(OtherArmChannels, BadChannelNamesAreNamed) {
  channels::ArmChannels c;
  c.status = "IIWA STATUS";
  KITT_EXPECT_THROW_MSG(channels::validate(c, "kitt-x"), "--status-channel = 'IIWA STATUS'");
  c = channels::ArmChannels{};
  c.command = c.status;
  KITT_EXPECT_THROW_MSG(channels::validate(c, "kitt-x"),
                        "--status-channel and --command-channel are both 'LWR_STATUS'");
  c = channels::ArmChannels{};
  c.fri_state = "";
  KITT_EXPECT_THROW_MSG(channels::validate(c, "kitt-x"), "--fri-state-channel = ''");
}

}  // namespace
}  // namespace kitt
