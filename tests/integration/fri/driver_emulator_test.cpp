// kitt-fri's node against the KRC emulator over loopback UDP (127.0.0.1), in lockstep on one
// thread: the emulator sends a datagram, the node answers it and publishes LWR_STATUS on memq,
// a test controller answers with LWR_COMMAND, the emulator reads the answer. Waits use
// deadlines (poll), never sleeps.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <memory>
#include <numbers>
#include <random>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/fri/emulator.hpp"
#include "kitt/fri/fri_node.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/harness/fri_lockstep.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::fri {
namespace {

constexpr JointArray kHome = {0, 0.85, 0, -1.6, 0, 0.7, 0};

// A controller on LWR_STATUS that answers every status with a command echoing its utime.
class TestController {
 public:
  enum class Mode { kSilent, kTrack, kSine, kEchoOld };

  explicit TestController(lcm::LCM& lcm) : lcm_(lcm) {
    lcm_.subscribe(channels::kLwrStatus, &TestController::onStatus, this);
    lcm_.subscribe(channels::kLwrFriState, &TestController::onFriState, this);
    target_.resize(7);
    for (int j = 0; j < 7; ++j) target_(j) = kHome[static_cast<size_t>(j)];
  }

  Mode mode = Mode::kSilent;
  double rate = 0.0008;     // rad per cycle in kTrack
  double amplitude = 0.02;  // rad in kSine
  double frequency = 10.0;  // Hz in kSine
  int64_t statuses = 0;
  int64_t first_status_utime = -1;
  core::RobotStatus last_status;
  core::JointVector last_command = core::JointVector::Zero(7);
  kitt::lwr_fri_state_t fri_state;
  bool have_fri_state = false;

  void setTarget(const core::JointVector& q) { target_ = q; }

 private:
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    kitt::lwr_status_t msg;
    if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    if (codec::decodeStatus(msg, 7, last_status) != codec::DecodeStatus::kOk) return;
    ++statuses;
    if (first_status_utime < 0) first_status_utime = last_status.utime;
    history_[static_cast<size_t>(statuses % 256)] = last_status.utime;
    if (mode == Mode::kSilent) return;
    core::JointCommand cmd;
    cmd.resize(7);
    cmd.has_position = true;
    cmd.utime = last_status.utime;
    for (int j = 0; j < 7; ++j) {
      const double base = last_status.q_cmd(j);
      switch (mode) {
        case Mode::kTrack:
          cmd.q(j) = base + std::clamp(target_(j) - base, -rate, rate);
          break;
        case Mode::kSine:
          cmd.q(j) = target_(j) + amplitude * std::sin(2.0 * std::numbers::pi * frequency *
                                                       static_cast<double>(statuses) * 1e-3 + j);
          break;
        case Mode::kEchoOld:
          cmd.q(j) = base + 0.0005;
          cmd.utime = history_[static_cast<size_t>((statuses + 56) % 256)];  // 200 statuses ago
          break;
        case Mode::kSilent:
          break;
      }
    }
    last_command = cmd.q;
    kitt::lwr_command_t out;
    codec::encodeCommand(cmd, out);
    lcm_.publish(channels::kLwrCommand, &out);
  }
  void onFriState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    have_fri_state = fri_state.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
  }

  lcm::LCM& lcm_;
  core::JointVector target_;
  std::array<int64_t, 256> history_{};
};

class DriverEmulatorTest : public ::testing::Test {
 protected:
  void start(const JointArray& q0 = kHome, const FaultConfig& faults = {}, double guard = 0.5) {
    model_ = std::make_unique<core::KinematicModel>(
        core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7"));
    params_ = DriverParams::fromModel(*model_);
    params_.start_guard = guard;
    plant_ = std::make_unique<SimplePlant>(q0, 0.0);
    fri_ = std::make_unique<harness::FriLockstep>(
        lcm_, *plant_, harness::FriLockstepConfig{.params = params_, .faults = faults});
    node_ = &fri_->node();
    krc_ = &fri_->krc();
    controller_ = std::make_unique<TestController>(lcm_);
  }

  void cycle() { fri_->cycle(); }

  // Cycles until @p done or @p max_cycles; returns whether done.
  template <typename Pred>
  bool runUntil(Pred done, int max_cycles) {
    return fri_->runUntil(done, max_cycles);
  }

  bool commanding() const { return krc_->state() == State::kCmd && krc_->drivesOn(); }
  double maxDeviation(const core::JointVector& q) const {
    double d = 0.0;
    for (int j = 0; j < 7; ++j) d = std::max(d, std::fabs(plant_->q()[static_cast<size_t>(j)] - q(j)));
    return d;
  }
  core::JointVector homeVector() const {
    core::JointVector q(7);
    for (int j = 0; j < 7; ++j) q(j) = kHome[static_cast<size_t>(j)];
    return q;
  }

  lcm::LCM lcm_{"memq://"};
  std::unique_ptr<core::KinematicModel> model_;
  DriverParams params_;
  std::unique_ptr<SimplePlant> plant_;
  std::unique_ptr<harness::FriLockstep> fri_;
  FriNode* node_ = nullptr;
  KrcEmulator* krc_ = nullptr;
  std::unique_ptr<TestController> controller_;
};

TEST_F(DriverEmulatorTest, HandshakeReachesCommandMode) {
  start();
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  EXPECT_EQ(krc_->krlStatus(), kKrlStatusCommand);
  EXPECT_EQ(krc_->quality(), Quality::kPerfect);
  EXPECT_EQ(krc_->stats().interpolation_errors, 0);
  EXPECT_EQ(krc_->stats().command_entries, 1);
  for (int i = 0; i < 100; ++i) cycle();
  const Counters& c = node_->state().counters;
  EXPECT_EQ(c.answers_sent, c.datagrams_received);
  EXPECT_EQ(c.datagrams_rejected, 0);
  ASSERT_TRUE(controller_->have_fri_state);
  EXPECT_EQ(controller_->fri_state.fri_state, kitt::lwr_fri_state_t::FRI_STATE_CMD);
  EXPECT_EQ(controller_->fri_state.quality, kitt::lwr_fri_state_t::QUALITY_PERFECT);
  EXPECT_EQ(controller_->fri_state.krl_status, kKrlStatusCommand);
  EXPECT_EQ(controller_->fri_state.hold_reason, "no_fresh_command");
  // Holding without commands: the joints did not move.
  EXPECT_LT(maxDeviation(homeVector()), 1e-6);
}

TEST_F(DriverEmulatorTest, CommandsReachTheEmulatedJoints) {
  start();
  core::JointVector target = homeVector();
  target << 0.1, 0.75, -0.1, -1.5, 0.1, 0.6, -0.1;
  controller_->setTarget(target);
  controller_->mode = TestController::Mode::kTrack;
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  ASSERT_TRUE(runUntil([&] { return maxDeviation(target) < 1e-5; }, 2000));
  EXPECT_EQ(krc_->stats().interpolation_errors, 0);
  EXPECT_LE(krc_->stats().max_step_ratio, params_.velocity_scale + 1e-6);
  EXPECT_GT(node_->state().counters.commands_accepted, 100);
  // LWR_STATUS reports the commanded set-point and the measured positions.
  EXPECT_NEAR(controller_->last_status.q(0), 0.1, 1e-5);
  EXPECT_NEAR(controller_->last_status.q_cmd(0), 0.1, 1e-5);
}

TEST_F(DriverEmulatorTest, StartGuardKeepsTheRobotStill) {
  // A controller left running commands a different position from the very first status.
  start(kHome, {}, 1.0);
  core::JointVector target = homeVector();
  target(0) = 0.2;
  controller_->setTarget(target);
  controller_->mode = TestController::Mode::kTrack;
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  // In command mode already, but within the guard: still at home.
  const double guard_end = node_->state().session_start_time + 1.0;
  while (node_->state().robot_time < guard_end - 0.01) {
    cycle();
    ASSERT_LT(maxDeviation(homeVector()), 1e-6) << "moved during the start guard";
  }
  EXPECT_GT(node_->state().counters.commands_guarded, 100);
  ASSERT_TRUE(runUntil([&] { return std::fabs(plant_->q()[0] - 0.2) < 1e-5; }, 1000));
}

TEST_F(DriverEmulatorTest, StaleCommandsHold) {
  start();
  controller_->mode = TestController::Mode::kEchoOld;
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  for (int i = 0; i < 300; ++i) cycle();
  EXPECT_LT(maxDeviation(homeVector()), 1e-6);
  EXPECT_GT(node_->state().counters.commands_stale, 100);
  EXPECT_EQ(node_->state().counters.commands_accepted, 0);
  // Fresh commands move the robot; when they stop, the driver holds where it is.
  core::JointVector target = homeVector();
  target(2) = 0.05;
  controller_->setTarget(target);
  controller_->mode = TestController::Mode::kTrack;
  ASSERT_TRUE(runUntil([&] { return std::fabs(plant_->q()[2] - 0.02) < 1e-3; }, 500));
  controller_->mode = TestController::Mode::kSilent;
  for (int i = 0; i < 30; ++i) cycle();
  const double held = plant_->q()[2];
  for (int i = 0; i < 200; ++i) cycle();
  EXPECT_EQ(plant_->q()[2], held);
  EXPECT_EQ(node_->state().hold_reason, HoldReason::kNoCommand);
  EXPECT_GE(node_->state().counters.hold_events, 1);
}

TEST_F(DriverEmulatorTest, LimitsClamp) {
  JointArray q0 = kHome;
  q0[1] = 2.0;  // A2, upper limit 2.094 rad
  start(q0);
  core::JointVector target = homeVector();
  target(1) = 2.3;
  controller_->setTarget(target);
  controller_->mode = TestController::Mode::kTrack;
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  for (int i = 0; i < 1000; ++i) {
    cycle();
    ASSERT_LE(plant_->q()[1], params_.upper(1) - params_.limit_margin + 1e-6);
  }
  EXPECT_NEAR(plant_->q()[1], params_.upper(1) - params_.limit_margin, 1e-6);
  EXPECT_GT(node_->state().counters.commands_clamped, 0);
}

struct FaultCase {
  const char* name;
  FaultConfig faults;
};

// gtest prints parameters byte by byte otherwise (and reads padding).
void PrintTo(const FaultCase& c, std::ostream* os) { *os << c.name; }

class DriverEmulatorFaultTest : public DriverEmulatorTest,
                                public ::testing::WithParamInterface<FaultCase> {};

// Under faults the KRC never sees a step above the driver's per-cycle limit and no
// interpolation error; once the faults stop, the driver is back in command mode, following.
TEST_P(DriverEmulatorFaultTest, NeverStepsAboveTheLimitAndRecovers) {
  start();
  controller_->mode = TestController::Mode::kSine;
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  krc_->setFaults(GetParam().faults);
  for (int i = 0; i < 3000; ++i) cycle();
  EXPECT_EQ(krc_->stats().interpolation_errors, 0);
  EXPECT_LE(krc_->stats().max_step_ratio, params_.velocity_scale + 1e-6);
  // The 10 Hz sine asks for more than the step limit: the limit was reached, not just respected.
  EXPECT_GT(krc_->stats().max_step_ratio, 0.9 * params_.velocity_scale);
  RecordProperty("fallbacks", static_cast<int>(krc_->stats().fallbacks));
  krc_->setFaults({});
  ASSERT_TRUE(runUntil([&] {
    return commanding() && node_->state().hold_reason == HoldReason::kNone;
  }, 4000)) << "no recovery; hold reason " << toString(node_->state().hold_reason)
            << ", KRC " << toString(krc_->state()) << " " << toString(krc_->quality());
  for (int i = 0; i < 200; ++i) cycle();
  EXPECT_EQ(node_->state().hold_reason, HoldReason::kNone);
  EXPECT_EQ(krc_->stats().interpolation_errors, 0);
  EXPECT_LE(krc_->stats().max_step_ratio, params_.velocity_scale + 1e-6);
  // Following: the set-point is within a few steps of the latest command.
  EXPECT_LT(maxDeviation(controller_->last_command), 0.01);
  const Counters& c = node_->state().counters;
  const FaultConfig& f = GetParam().faults;
  if (f.loss > 0) {
    EXPECT_GT(c.datagrams_lost, 0);
    EXPECT_GT(krc_->stats().answers_dropped, 0);
  }
  if (f.duplicate > 0) {
    EXPECT_GT(c.datagrams_duplicate, 0);
  }
  if (f.reorder > 0 || f.delay > 0) {
    EXPECT_GT(c.datagrams_late, 0);
  }
  if (f.corrupt > 0 || f.truncate > 0) {
    EXPECT_GT(c.datagrams_rejected, 0);
  }
}

FaultConfig faults(double loss, double delay, double reorder, double duplicate, double corrupt,
                   double truncate, uint32_t seed) {
  FaultConfig f;
  f.loss = loss;
  f.delay = delay;
  f.reorder = reorder;
  f.duplicate = duplicate;
  f.corrupt = corrupt;
  f.truncate = truncate;
  f.seed = seed;
  return f;
}

INSTANTIATE_TEST_SUITE_P(
    Faults, DriverEmulatorFaultTest,
    ::testing::Values(FaultCase{"loss1", faults(0.01, 0, 0, 0, 0, 0, 11)},
                      FaultCase{"loss10", faults(0.10, 0, 0, 0, 0, 0, 12)},
                      FaultCase{"reorder_duplicate", faults(0, 0, 0.05, 0.05, 0, 0, 13)},
                      FaultCase{"delay", faults(0, 0.03, 0, 0, 0, 0, 14)},
                      FaultCase{"corrupt_truncate", faults(0, 0, 0, 0, 0.03, 0.02, 15)},
                      FaultCase{"everything", faults(0.02, 0.01, 0.02, 0.02, 0.01, 0.01, 16)}),
    [](const ::testing::TestParamInfo<FaultCase>& p) { return std::string(p.param.name); });

TEST_F(DriverEmulatorTest, KrcRestartResynchronises) {
  start();
  core::JointVector target = homeVector();
  target(3) = -1.5;
  controller_->setTarget(target);
  controller_->mode = TestController::Mode::kTrack;
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  for (int i = 0; i < 1500; ++i) cycle();  // KRC clock past 1 s
  ASSERT_EQ(node_->state().hold_reason, HoldReason::kNone);
  krc_->restart(300);
  ASSERT_TRUE(runUntil([&] { return krc_->state() == State::kMon; }, 1000));
  EXPECT_EQ(node_->state().counters.resyncs, 1);
  target(3) = -1.45;
  controller_->setTarget(target);
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  ASSERT_TRUE(runUntil([&] { return maxDeviation(target) < 1e-5; }, 3000));
  EXPECT_EQ(krc_->stats().interpolation_errors, 0);
  EXPECT_EQ(krc_->stats().command_entries, 2);
  EXPECT_LE(krc_->stats().max_step_ratio, params_.velocity_scale + 1e-6);
}

// Found by fuzz/lcm_messages_fuzz (KITT_FUZZ_LCM_REUSE=1): the node decoded into a long-lived
// message, and lcm-gen's decode keeps an array announced empty as the previous message had it; so
// after one torque-only LWR_COMMAND every position command carried 7 stale torques and was
// rejected as a size mismatch until kitt-fri restarted.
TEST_F(DriverEmulatorTest, PositionCommandsAfterATorqueOnlyCommandAreAccepted) {
  start();
  core::JointVector target = homeVector();
  target(0) = 0.05;
  controller_->setTarget(target);
  controller_->mode = TestController::Mode::kTrack;
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  // Past the start guard, following position commands.
  const double guard_end = node_->state().session_start_time + params_.start_guard;
  ASSERT_TRUE(runUntil([&] { return node_->state().robot_time > guard_end + 0.05; }, 3000));
  ASSERT_GT(node_->state().counters.commands_accepted, 40);
  core::JointCommand torques;
  torques.resize(7);
  torques.has_position = false;
  torques.has_torque = true;
  torques.tau.setZero();
  torques.utime = controller_->last_status.utime;
  kitt::lwr_command_t out;
  codec::encodeCommand(torques, out);
  ASSERT_EQ(out.num_joints, 0);
  ASSERT_EQ(out.num_torques, 7);
  lcm_.publish(channels::kLwrCommand, &out);
  cycle();
  const int64_t accepted = node_->state().counters.commands_accepted;
  const int64_t rejected = node_->state().counters.commands_rejected;
  for (int i = 0; i < 200; ++i) cycle();
  EXPECT_GE(node_->state().counters.commands_accepted - accepted, 190);
  EXPECT_EQ(node_->state().counters.commands_rejected, rejected);
  ASSERT_TRUE(runUntil([&] { return maxDeviation(target) < 1e-5; }, 2000));
}

}  // namespace
}  // namespace kitt::fri
