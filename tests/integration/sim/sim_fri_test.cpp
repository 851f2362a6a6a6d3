// kitt-sim's FRI mode in-process: the Simulator behind FriPlant drives the KRC emulator, which
// talks FRI 1.x over loopback UDP (127.0.0.1, ephemeral port) to kitt-fri's FriNode; the node
// publishes LWR_STATUS on memq and a test controller answers with LWR_COMMAND moving A1.
// Lockstep on one thread; waits use deadlines (poll), never sleeps. The executable test runs
// `kitt-sim --fri 127.0.0.1:PORT --lockstep` as a child process against the in-process node.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/fri/emulator.hpp"
#include "kitt/fri/fri_node.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/sim/fri_plant.hpp"
#include "kitt/sim/fri_sim_node.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/harness/fri_lockstep.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::sim {
namespace {

constexpr fri::JointArray kHome = {0, 0.85, 0, -1.6, 0, 0.7, 0};

// Answers every LWR_STATUS with a position command moving A1 towards target at `rate` rad per
// cycle from the driver's commanded position.
class Controller {
 public:
  explicit Controller(lcm::LCM& lcm) : lcm_(lcm) {
    lcm_.subscribe(channels::kLwrStatus, &Controller::onStatus, this);
  }
  bool active = false;
  double target = 0.0;
  double rate = 0.0005;
  int64_t statuses = 0;
  int64_t commands = 0;
  core::RobotStatus last;

 private:
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    kitt::lwr_status_t msg;
    if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    if (codec::decodeStatus(msg, 7, last) != codec::DecodeStatus::kOk) return;
    ++statuses;
    if (!active) return;
    core::JointCommand cmd;
    cmd.resize(7);
    cmd.has_position = true;
    cmd.utime = last.utime;
    for (int j = 0; j < 7; ++j) cmd.q(j) = last.q_cmd(j);
    cmd.q(0) += std::clamp(target - last.q_cmd(0), -rate, rate);
    kitt::lwr_command_t out;
    codec::encodeCommand(cmd, out);
    lcm_.publish(channels::kLwrCommand, &out);
    ++commands;
  }
  lcm::LCM& lcm_;
};

class SimFriTest : public ::testing::Test {
 protected:
  SimFriTest()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")) {
    core::JointVector q0(7);
    for (int j = 0; j < 7; ++j) q0(j) = kHome[static_cast<size_t>(j)];
    sim_ = std::make_unique<Simulator>(model_, q0);
    plant_ = std::make_unique<FriPlant>(*sim_);
    params_ = fri::DriverParams::fromModel(model_);
    params_.start_guard = 0.3;
    fri_ = std::make_unique<harness::FriLockstep>(lcm_, *plant_,
                                                  harness::FriLockstepConfig{.params = params_});
    node_ = &fri_->node();
    krc_ = &fri_->krc();
    controller_ = std::make_unique<Controller>(lcm_);
  }

  void cycle() { fri_->cycle(); }
  template <typename Pred>
  bool runUntil(Pred done, int max_cycles) {
    return fri_->runUntil(done, max_cycles);
  }
  bool commanding() const { return krc_->state() == fri::State::kCmd && krc_->drivesOn(); }
  double simQ(int j) const { return sim_->output().status.q(j); }

  lcm::LCM lcm_{"memq://"};
  core::KinematicModel model_;
  std::unique_ptr<Simulator> sim_;
  std::unique_ptr<FriPlant> plant_;
  fri::DriverParams params_;
  std::unique_ptr<harness::FriLockstep> fri_;
  fri::FriNode* node_ = nullptr;
  fri::KrcEmulator* krc_ = nullptr;
  std::unique_ptr<Controller> controller_;
};

TEST_F(SimFriTest, SimulatedJointFollowsCommandsThroughKittFri) {
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000)) << "no command mode";
  EXPECT_EQ(krc_->quality(), fri::Quality::kPerfect);
  // Holding without commands: the simulated arm stays at home.
  for (int i = 0; i < 50; ++i) cycle();
  EXPECT_NEAR(simQ(0), kHome[0], 1e-3);

  // Past the driver's start guard, move A1 by +0.1 rad (0.5 rad/s).
  controller_->active = true;
  controller_->target = kHome[0] + 0.1;
  const int64_t before = node_->state().counters.commands_accepted;
  ASSERT_TRUE(runUntil([&] { return node_->state().counters.commands_accepted > before; }, 1000));
  // While moving, the simulated joint tracks the KRC set-point.
  constexpr double kTrackTolerance = 2e-3;  // rad, during the 0.5 rad/s ramp
  double max_lag = 0.0;
  const bool reached = runUntil(
      [&] {
        max_lag = std::max(max_lag, std::fabs(krc_->setpoint()[0] - simQ(0)));
        return std::fabs(controller_->target - simQ(0)) < 1e-3;
      },
      2000);
  ASSERT_TRUE(reached) << "A1 at " << simQ(0) << ", set-point " << krc_->setpoint()[0];
  for (int i = 0; i < 200; ++i) cycle();  // settle
  constexpr double kFinalTolerance = 1e-3;  // rad
  std::printf("A1 max lag while moving %.3g rad; final error %.3g rad; other joints max %.3g rad\n",
              max_lag, std::fabs(controller_->target - simQ(0)),
              [&] {
                double d = 0.0;
                for (int j = 1; j < 7; ++j) d = std::max(d, std::fabs(simQ(j) - kHome[static_cast<size_t>(j)]));
                return d;
              }());
  EXPECT_LT(max_lag, kTrackTolerance);
  EXPECT_NEAR(simQ(0), controller_->target, kFinalTolerance);
  for (int j = 1; j < 7; ++j) EXPECT_NEAR(simQ(j), kHome[static_cast<size_t>(j)], kFinalTolerance);

  // LWR_STATUS comes from kitt-fri: utime on the host clock (KRC time + the session's offset;
  // lockstep runs faster than the wall clock, so it may be ahead), where the Simulator's own
  // starts at 0; one status per answered datagram; the measured positions are the simulated ones.
  EXPECT_NEAR(static_cast<double>(controller_->last.utime),
              static_cast<double>(fri::hostTimeMicros()), 60e6);
  EXPECT_LT(sim_->utime(), 60'000'000);
  EXPECT_GE(controller_->statuses, node_->state().counters.answers_sent - 1);
  EXPECT_NEAR(controller_->last.q(0), simQ(0), 1e-4);
  EXPECT_NEAR(controller_->last.q_cmd(0), controller_->target, 1e-6);
  EXPECT_EQ(krc_->stats().interpolation_errors, 0);
  EXPECT_EQ(krc_->stats().fallbacks, 0);
  EXPECT_GT(sim_->output().counters.accepted, 100);
  EXPECT_TRUE(sim_->output().healthy);
}

TEST_F(SimFriTest, PushShowsAsExternalTorqueOnKittFriStatus) {
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  for (int i = 0; i < 50; ++i) cycle();
  const double before = std::fabs(controller_->last.tau_ext(0));
  Push p;
  ASSERT_TRUE(sim_->makePush("link_7", core::Vector3::Zero(), core::Vector3(0, 30, 0), 0.2, p));
  ASSERT_TRUE(plant_->addPush(p));
  double peak = 0.0;
  for (int i = 0; i < 150; ++i) {
    cycle();
    peak = std::max(peak, std::fabs(controller_->last.tau_ext(0)));
  }
  std::printf("A1 |tau_ext| before the push %.3g Nm, peak %.3g Nm\n", before, peak);
  EXPECT_LT(before, 1.0);
  EXPECT_GT(peak, 5.0);
}

// Joint impedance on the ODE arm (FriPlant's file comment): only a torque-mode simulator
// models it; at zero stiffness a 10 N push on the flange moves the gravity-compensated arm,
// with stiffness the servo holds the set-point against the same push.
TEST(FriPlantTest, TorqueModeModelsGravityCompensationAndStiffJointsAsTheServo) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  core::JointVector q0(7);
  for (int j = 0; j < 7; ++j) q0(j) = kHome[static_cast<size_t>(j)];
  {
    Simulator position_sim(model, q0);
    FriPlant plant(position_sim);
    EXPECT_FALSE(plant.supportsImpedance());
    fri::EmulatorConfig config;
    config.strategy = 30;
    KITT_EXPECT_THROW_MSG(fri::KrcEmulator krc(config, plant), "supportsImpedance");
  }
  auto moved = [&](double stiffness) {
    SimParams params;
    params.mode = ControlMode::kTorque;
    Simulator sim(model, q0, params);
    FriPlant plant(sim);
    EXPECT_TRUE(plant.supportsImpedance());
    fri::JointArray q_set{};
    for (int j = 0; j < 7; ++j) q_set[static_cast<size_t>(j)] = kHome[static_cast<size_t>(j)];
    fri::JointImpedance imp;
    imp.stiffness.fill(stiffness);
    for (int i = 0; i < 600; ++i) plant.stepImpedance(0.001, q_set, imp);  // past the guard
    const core::Vector3 before = sim.output().X_WT.translation();
    Push push;
    push.body = 7;
    push.f_W = core::Vector3(0.0, 10.0, 0.0);
    push.duration = 0.3;
    EXPECT_TRUE(plant.addPush(push));
    for (int i = 0; i < 300; ++i) plant.stepImpedance(0.001, q_set, imp);
    return (sim.output().X_WT.translation() - before).norm();
  };
  const double free = moved(0.0);
  const double stiff = moved(1000.0);
  std::printf("10 N for 0.3 s on the flange: %.1f mm at zero stiffness, %.2f mm stiff\n",
              free * 1e3, stiff * 1e3);
  // Measured: 281.8 mm free (a light model arm, torque-mode damping only), 0.00 mm stiff.
  EXPECT_GT(free, 0.14);
  EXPECT_LT(stiff, 1e-3);
}

// Starts @p args (argv[0] the program) with stdout and stderr to @p log; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs kitt-sim with @p args to completion (deadline 10 s); returns the exit code (-1: killed).
int runSim(const std::vector<std::string>& args, std::string& output) {
  std::vector<std::string> all = {test::binDir() + "/kitt-sim", "--lcm-url", "memq://"};
  all.insert(all.end(), args.begin(), args.end());
  const std::string log = test::binaryDir() + "/tests/sim_fri_test_" + std::to_string(getpid()) + ".log";
  const pid_t pid = spawn(all, log);
  if (pid < 0) return -2;
  int status = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      output = readFile(log);
      return -1;
    }
    usleep(1000);  // polling the child's exit, not synchronisation
  }
  output = readFile(log);
  std::remove(log.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(SimFriExeTest, BadFriAddressIsAClearError) {
  for (const char* bad : {"nonsense", "127.0.0.1", "127.0.0.1:99999", "1.2.3:49938", ":49938"}) {
    std::string out;
    EXPECT_EQ(runSim({"--fri", bad}, out), 1) << bad << ": " << out;
    EXPECT_NE(out.find(std::string("--fri '") + bad + "': expected HOST:PORT"), std::string::npos)
        << out;
  }
  std::string out;
  EXPECT_EQ(runSim({"--fri", "127.0.0.1:49938", "--mode", "torque"}, out), 1) << out;
  EXPECT_NE(out.find("--mode torque with --fri"), std::string::npos) << out;
}

TEST_F(SimFriTest, KittSimExecutableDrivesKittFri) {
  controller_->active = true;
  controller_->target = kHome[0] + 0.1;
  const std::string log =
      test::binaryDir() + "/tests/sim_fri_exe_" + std::to_string(getpid()) + ".log";
  const pid_t pid = spawn({test::binDir() + "/kitt-sim", "--lcm-url", "memq://", "--fri",
                           "127.0.0.1:" + std::to_string(node_->port()), "--lockstep",
                           "--duration", "3"},
                          log);
  ASSERT_GT(pid, 0);
  int status = 0;
  bool exited = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (std::chrono::steady_clock::now() < deadline) {
    node_->spinOnce(5);
    if (waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
  }
  if (!exited) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  const std::string out = readFile(log);
  std::remove(log.c_str());
  ASSERT_TRUE(exited) << out;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  std::printf("%s", out.c_str());
  EXPECT_NE(out.find("FRI state CMD"), std::string::npos) << out;
  EXPECT_NE(out.find("interpolation errors 0, command entries 1"), std::string::npos) << out;
  EXPECT_GT(node_->state().counters.commands_accepted, 100);
  // The last LWR_STATUS (from kitt-fri) reports the simulated A1 at the target.
  EXPECT_NEAR(controller_->last.q(0), controller_->target, 1e-3);
  EXPECT_NEAR(controller_->last.q(1), kHome[1], 1e-3);
  EXPECT_GT(controller_->last.utime, 1'000'000'000'000'000);  // host clock, not sim time
}

// kitt-sim --fri's node in-process, on one thread with kitt-fri's node: FriSimNode plays the KRC
// toward the FriNode over loopback UDP and takes the simulated human's pushes from SIM_PUSH on
// the bus (memq); a push on the bus shows on kitt-fri's LWR_STATUS as external torque, and bad
// pushes are counted, not applied.
class FriSimNodeTest : public ::testing::Test {
 protected:
  static core::JointVector home() {
    core::JointVector q0(7);
    for (int j = 0; j < 7; ++j) q0(j) = kHome[static_cast<size_t>(j)];
    return q0;
  }
  core::KinematicModel model{
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")};
  Simulator sim{model, home()};
  lcm::LCM lcm{"memq://"};
};

TEST_F(FriSimNodeTest, PushesFromTheBusShowOnKittFrisStatus) {
  fri::NodeConfig nc;
  nc.bind_address = "127.0.0.1";
  nc.port = 0;
  fri::DriverParams params = fri::DriverParams::fromModel(model);
  params.start_guard = 0.3;
  fri::FriNode driver(lcm, params, nc);
  Controller controller(lcm);
  FriSimConfig config;
  config.remote = "127.0.0.1:" + std::to_string(driver.port());
  config.lockstep = true;
  config.log_state_changes = false;
  FriSimNode node(lcm, sim, config);
  const auto cycle = [&] {
    node.tick();
    const bool expect = node.krc().answerExpected();
    driver.spinOnce(expect ? 500 : 1);
    node.finishCycle(expect ? 500 : 1);
  };
  int cycles = 0;
  while (!(node.krc().state() == fri::State::kCmd && node.krc().drivesOn()) && cycles < 3000) {
    cycle();
    ++cycles;
  }
  ASSERT_LT(cycles, 3000) << "no command mode";
  EXPECT_GE(node.stats().state_changes, 2);  // off -> monitor -> command
  for (int i = 0; i < 50; ++i) cycle();
  const double before = std::fabs(controller.last.tau_ext(0));

  kitt::sim_push_t push;
  push.utime = controller.last.utime;
  push.link = "link_7";
  push.point[0] = push.point[1] = push.point[2] = 0.0;
  push.force[0] = 0.0;
  push.force[1] = 30.0;
  push.force[2] = 0.0;
  push.duration = 0.2;
  lcm.publish(channels::kSimPush, &push);
  double peak = 0.0;
  for (int i = 0; i < 150; ++i) {
    cycle();
    peak = std::max(peak, std::fabs(controller.last.tau_ext(0)));
  }
  std::printf("A1 |tau_ext| before the push on SIM_PUSH %.3g Nm, peak %.3g Nm\n", before, peak);
  EXPECT_LT(before, 1e-3);  // measured 7e-10 Nm: no push, the observer reads rounding
  EXPECT_GT(peak, 8.0);     // measured 16.5 Nm (30 N at the flange about A1); half of it
  EXPECT_EQ(node.stats().pushes_received, 1);

  // An unknown link and an undecodable message: counted by the Simulator as rejected pushes.
  const int64_t rejected = sim.output().counters.pushes_rejected;
  push.link = "no_such_link";
  lcm.publish(channels::kSimPush, &push);
  const char garbage[5] = {1, 2, 3, 4, 5};
  lcm.publish(channels::kSimPush, garbage, sizeof garbage);
  for (int i = 0; i < 5; ++i) cycle();
  EXPECT_EQ(node.stats().pushes_received, 3);
  EXPECT_EQ(node.stats().pushes_undecodable, 1);
  EXPECT_EQ(sim.output().counters.pushes_rejected, rejected + 2);
  EXPECT_EQ(node.krc().stats().interpolation_errors, 0);
  EXPECT_TRUE(sim.output().healthy);
}

TEST_F(FriSimNodeTest, BadOptionsNameTheOption) {
  FriSimConfig config;
  config.remote = "nonsense";
  KITT_EXPECT_THROW_MSG(FriSimNode(lcm, sim, config), "--fri 'nonsense': expected HOST:PORT");
  config.remote = "127.0.0.1:49938";
  config.cycle = 0.5;
  KITT_EXPECT_THROW_MSG(FriSimNode(lcm, sim, config), "--fri-cycle 0.5");
  config.cycle = 0.001;
  config.lockstep_timeout = 0.0;
  KITT_EXPECT_THROW_MSG(FriSimNode(lcm, sim, config), "--lockstep-timeout");
}

}  // namespace
}  // namespace kitt::sim
