// kitt-fri in joint impedance (KRL strategy 30) against the KRC emulator over 127.0.0.1, in
// lockstep on one thread (harness::FriLockstep): the handshake through monitor mode into 30,
// switching 10 <-> 30 only in monitor mode, gravity compensation moving with the hand, the hold
// when commands stop, the impedance limits and their per-cycle change on the wire, and loss /
// reorder bursts. Waits use deadlines (poll), never sleeps.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <memory>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/fri/emulator.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/fri/fri_node.hpp"
#include "kitt/fri/sign_check.hpp"
#include "kitt/harness/fri_lockstep.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_impedance_command_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::fri {
namespace {

constexpr JointArray kHome = {0, 0.85, 0, -1.6, 0, 0.7, 0};

// A controller answering every LWR_STATUS with an LWR_COMMAND and, unless told not to, an
// LWR_IMPEDANCE_COMMAND (the same values on every joint).
class ImpedanceController {
 public:
  explicit ImpedanceController(lcm::LCM& lcm) : lcm_(lcm) {
    lcm_.subscribe(channels::kLwrStatus, &ImpedanceController::onStatus, this);
    lcm_.subscribe(channels::kLwrFriState, &ImpedanceController::onFriState, this);
  }

  bool silent = true;           // publish nothing
  bool send_impedance = true;   // publish LWR_IMPEDANCE_COMMAND too
  bool track_measured = true;   // q_cmd = q_msr (gravity compensation); else the set-point
  int32_t strategy = kKrlStrategyJointImpedance;
  double stiffness = 0.0;
  double damping = 0.0;
  double torque = 0.0;
  core::RobotStatus last_status;
  kitt::lwr_fri_state_t fri_state;
  bool have_fri_state = false;

 private:
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    kitt::lwr_status_t msg;
    if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    if (codec::decodeStatus(msg, 7, last_status) != codec::DecodeStatus::kOk) return;
    if (silent) return;
    core::JointCommand cmd;
    cmd.resize(7);
    cmd.has_position = true;
    cmd.utime = last_status.utime;
    cmd.q = track_measured ? last_status.q : last_status.q_cmd;
    kitt::lwr_command_t out;
    codec::encodeCommand(cmd, out);
    lcm_.publish(channels::kLwrCommand, &out);
    if (!send_impedance) return;
    kitt::lwr_impedance_command_t imp;
    imp.utime = last_status.utime;
    imp.control_strategy = strategy;
    imp.num_joints = 7;
    imp.stiffness.assign(7, stiffness);
    imp.damping.assign(7, damping);
    imp.torque.assign(7, torque);
    lcm_.publish(channels::kLwrImpedanceCommand, &imp);
  }
  void onFriState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    have_fri_state = fri_state.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
  }

  lcm::LCM& lcm_;
};

class ImpedanceEmulatorTest : public ::testing::Test {
 protected:
  void start(int32_t driver_strategy) {
    model_ = std::make_unique<core::KinematicModel>(
        core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7"));
    params_ = DriverParams::fromModel(*model_);
    params_.start_guard = 0.1;
    params_.strategy = driver_strategy;
    plant_ = std::make_unique<SimplePlant>(kHome, 0.0);
    // The emulated KRL program starts in strategy 10, as krl/kitt_fri.src.
    fri_ = std::make_unique<harness::FriLockstep>(
        lcm_, *plant_, harness::FriLockstepConfig{.params = params_, .simulated_clock = true});
    node_ = &fri_->node();
    krc_ = &fri_->krc();
    controller_ = std::make_unique<ImpedanceController>(lcm_);
  }
  void cycle() { fri_->cycle(); }
  void cycles(int n) {
    for (int i = 0; i < n; ++i) cycle();
  }
  template <typename Pred>
  bool runUntil(Pred done, int max_cycles) {
    return fri_->runUntil(done, max_cycles);
  }
  bool commanding() const { return krc_->state() == State::kCmd && krc_->drivesOn(); }
  bool commandingIn(int32_t strategy) const { return commanding() && krc_->strategy() == strategy; }
  const EmulatorStats& stats() const { return krc_->stats(); }
  const Counters& counters() const { return node_->state().counters; }
  // Into strategy 30, the controller sending (k, d, tau), and 100 cycles for the ramps.
  void enterImpedance(double k, double d, double tau) {
    start(kKrlStrategyJointImpedance);
    controller_->silent = false;
    controller_->stiffness = k;
    controller_->damping = d;
    controller_->torque = tau;
    ASSERT_TRUE(runUntil([&] { return commandingIn(kKrlStrategyJointImpedance); }, 3000));
    cycles(300);  // past the start guard and the ramps
    ASSERT_EQ(node_->state().hold_reason, HoldReason::kNone);
  }

  lcm::LCM lcm_{"memq://"};
  std::unique_ptr<core::KinematicModel> model_;
  DriverParams params_;
  std::unique_ptr<SimplePlant> plant_;
  std::unique_ptr<harness::FriLockstep> fri_;
  FriNode* node_ = nullptr;
  KrcEmulator* krc_ = nullptr;
  std::unique_ptr<ImpedanceController> controller_;
};

TEST_F(ImpedanceEmulatorTest, HandshakeSwitchesTheKrlProgramInMonitorModeThenStarts) {
  start(kKrlStrategyJointImpedance);
  ASSERT_EQ(krc_->strategy(), kKrlStrategyPosition);
  ASSERT_TRUE(runUntil([&] { return commanding(); }, 3000));
  EXPECT_EQ(krc_->strategy(), kKrlStrategyJointImpedance);
  EXPECT_EQ(stats().strategy_changes, 1);
  EXPECT_EQ(stats().command_entries, 1);
  EXPECT_EQ(stats().start_refusals, 0) << "the flags fitted 30 before friStart";
  cycles(200);
  EXPECT_EQ(stats().command_errors, 0);
  EXPECT_EQ(stats().interpolation_errors, 0);
  EXPECT_GT(stats().cycles_in_impedance, 150);
  // No impedance command: the KRC holds at the driver's hold impedance, not limp.
  for (double k : krc_->impedance().stiffness) EXPECT_EQ(k, params_.impedance.hold_stiffness);
  for (double d : krc_->impedance().damping) EXPECT_NEAR(d, 0.7, 1e-6);
  EXPECT_EQ(stats().min_stiffness, params_.impedance.hold_stiffness);
  ASSERT_TRUE(controller_->have_fri_state);
  EXPECT_EQ(controller_->fri_state.krl_strategy, kKrlStrategyJointImpedance);
  EXPECT_EQ(controller_->fri_state.desired_strategy, kKrlStrategyJointImpedance);
  EXPECT_EQ(controller_->fri_state.control_mode, kitt::lwr_fri_state_t::CONTROL_JNT_IMP);
  EXPECT_EQ(controller_->fri_state.stiffness_min, params_.impedance.hold_stiffness);
}

TEST_F(ImpedanceEmulatorTest, SwitchingBetween10And30GoesThroughMonitorMode) {
  start(kKrlStrategyPosition);
  controller_->silent = false;
  controller_->track_measured = false;
  controller_->strategy = kKrlStrategyPosition;
  controller_->stiffness = 1000.0;
  controller_->damping = 0.7;
  ASSERT_TRUE(runUntil([&] { return commandingIn(kKrlStrategyPosition); }, 3000));
  cycles(200);
  EXPECT_EQ(node_->state().hold_reason, HoldReason::kNone);
  EXPECT_EQ(stats().cycles_in_impedance, 0);
  // The controller asks for 30: friStop, the switch in monitor mode, friStart in 30.
  controller_->strategy = kKrlStrategyJointImpedance;
  bool left_command_mode = false;
  ASSERT_TRUE(runUntil([&] {
    if (krc_->state() == State::kMon) left_command_mode = true;
    // The KRL program never runs 30 while command mode started in 10 is on.
    EXPECT_FALSE(krc_->state() == State::kCmd && krc_->strategy() == kKrlStrategyJointImpedance &&
                 !left_command_mode);
    return commandingIn(kKrlStrategyJointImpedance);
  }, 3000));
  EXPECT_TRUE(left_command_mode);
  EXPECT_EQ(stats().command_entries, 2);
  EXPECT_EQ(stats().strategy_changes, 1);
  cycles(300);
  EXPECT_EQ(node_->state().hold_reason, HoldReason::kNone);
  EXPECT_GT(stats().cycles_in_impedance, 200);
  // And back to 10.
  controller_->strategy = kKrlStrategyPosition;
  ASSERT_TRUE(runUntil([&] { return commandingIn(kKrlStrategyPosition); }, 3000));
  EXPECT_EQ(stats().command_entries, 3);
  EXPECT_EQ(stats().strategy_changes, 2);
  cycles(200);
  EXPECT_EQ(node_->state().hold_reason, HoldReason::kNone);
  EXPECT_EQ(stats().command_errors, 0) << "cmdFlags never changed in command mode";
  EXPECT_EQ(stats().interpolation_errors, 0);
  EXPECT_EQ(stats().start_refusals, 0);
  EXPECT_EQ(counters().strategy_changes, 2);
}

TEST_F(ImpedanceEmulatorTest, GravityCompensationMovesWithTheHandAndTheHoldCatchesTheArm) {
  enterImpedance(0.0, 0.0, 0.0);
  EXPECT_EQ(stats().cycles_in_impedance, stats().cycles_in_command);
  for (double k : krc_->impedance().stiffness) EXPECT_EQ(k, 0.0);
  // The hand pushes joint 4 with 2 Nm for 0.5 s. The plant: I = 0.5 kg m^2, b = 5 Nm s/rad,
  // so v -> 0.4 rad/s with tau = 0.1 s: 0.4 * (0.5 - 0.1 (1 - e^-5)) = 0.160 rad.
  JointArray push{};
  push[3] = 2.0;
  plant_->setExternalTorque(push);
  const double q0 = plant_->q()[3];
  cycles(500);
  const double moved = plant_->q()[3] - q0;
  EXPECT_NEAR(moved, 0.160, 0.01);
  EXPECT_EQ(node_->state().hold_reason, HoldReason::kNone);
  RecordProperty("moved_free_mrad", static_cast<int>(std::lround(moved * 1e3)));
  // The controller stops with the hand still pushing: the driver holds where the arm was and
  // raises the stiffness to the hold value at its rate (1000 Nm/rad in 50 ms).
  controller_->silent = true;
  ASSERT_TRUE(runUntil([&] { return node_->state().hold_reason == HoldReason::kNoCommand; }, 100));
  const double at_hold = plant_->q()[3];
  cycles(500);
  for (double k : krc_->impedance().stiffness) EXPECT_EQ(k, params_.impedance.hold_stiffness);
  EXPECT_LT(std::fabs(plant_->qd()[3]), 1e-3) << "the arm stopped";
  // Where it stopped: the latched position plus the 2 Nm on 1000 Nm/rad (2 mrad); the
  // position was latched when the hold began, a cycle before at_hold (0.4 mrad at 0.4 rad/s).
  const double after = plant_->q()[3] - at_hold;
  EXPECT_NEAR(after, 0.002, 0.001);
  RecordProperty("travel_after_hold_mrad", static_cast<int>(std::lround(after * 1e3)));
  EXPECT_EQ(stats().command_errors, 0);
  EXPECT_EQ(stats().interpolation_errors, 0);
}

TEST_F(ImpedanceEmulatorTest, AStiffImpedanceBarelyYieldsToTheSamePush) {
  enterImpedance(1000.0, 0.7, 0.0);
  controller_->track_measured = false;  // the set-point stays where it is
  JointArray push{};
  push[3] = 2.0;
  plant_->setExternalTorque(push);
  const double q0 = plant_->q()[3];
  cycles(500);
  // 2 Nm on 1000 Nm/rad: 2 mrad (against 160 mrad at zero stiffness).
  EXPECT_NEAR(plant_->q()[3] - q0, 0.002, 2e-4);
}

TEST_F(ImpedanceEmulatorTest, LimitsAndTheirPerCycleChangeHoldOnTheWire) {
  enterImpedance(5000.0, 1.5, 100.0);  // every value above its limit
  cycles(200);
  const ImpedanceParams& ip = params_.impedance;
  EXPECT_NEAR(stats().max_stiffness, ip.max_stiffness, 1e-3);
  EXPECT_LE(stats().max_stiffness, ip.max_stiffness + 1e-3);
  EXPECT_NEAR(stats().max_abs_torque, ip.max_torque.maxCoeff(), 1e-4);
  for (double d : krc_->impedance().damping) EXPECT_NEAR(d, 1.0, 1e-6);
  // From the hold values the ramps ran at their limits, never above.
  EXPECT_NEAR(stats().max_stiffness_change, ip.max_stiffness_rate * 1e-3, 1e-3);
  EXPECT_NEAR(stats().max_torque_change, ip.max_torque_rate * 1e-3, 1e-5);
  EXPECT_NEAR(stats().max_damping_change, ip.max_damping_rate * 1e-3, 1e-6);
  // The controller drops to zero stiffness at once: the KRC sees the same ramp down.
  controller_->stiffness = 0.0;
  cycles(200);
  for (double k : krc_->impedance().stiffness) EXPECT_EQ(k, 0.0);
  EXPECT_NEAR(stats().max_stiffness_change, ip.max_stiffness_rate * 1e-3, 1e-3);
  EXPECT_GT(counters().impedance_clamped, 400);
  EXPECT_GT(counters().impedance_rate_limited, 0);
  EXPECT_EQ(stats().command_errors, 0);
}

TEST_F(ImpedanceEmulatorTest, LossAndReorderBurstsKeepTheChangesBoundedAndRecover) {
  enterImpedance(0.0, 0.7, 0.0);
  FaultConfig f;
  f.loss = 0.05;
  f.reorder = 0.05;
  f.duplicate = 0.05;
  f.delay = 0.02;
  f.seed = 7;
  krc_->setFaults(f);
  const ImpedanceParams& ip = params_.impedance;
  for (int i = 0; i < 3000; ++i) {
    // The controller alternates 0 and 2000 Nm/rad every 0.15 s, and +-5 Nm.
    const bool high = (i / 150) % 2 == 0;
    controller_->stiffness = high ? 2000.0 : 0.0;
    controller_->torque = high ? 5.0 : -5.0;
    cycle();
  }
  // The KRC does not report the stiffness it runs, so a lost answer adds its change to the
  // next: the KRC sees at most (1 + answers lost in a row) steps. The emulator drops command
  // mode at 5 misses in a row (quality UNACCEPTABLE), so 5 steps is the physical bound.
  const double k_step = ip.max_stiffness_rate * 1e-3;
  EXPECT_LE(stats().max_stiffness_change, 5.0 * k_step + 1e-3);
  EXPECT_LE(stats().max_torque_change, 5.0 * ip.max_torque_rate * 1e-3 + 1e-5);
  RecordProperty("max_stiffness_change_steps",
                 static_cast<int>(std::lround(stats().max_stiffness_change / k_step)));
  EXPECT_EQ(stats().command_errors, 0);
  EXPECT_EQ(stats().interpolation_errors, 0);
  EXPECT_GT(counters().datagrams_lost, 0);
  EXPECT_GT(counters().datagrams_late, 0);
  krc_->setFaults({});
  controller_->stiffness = 300.0;
  controller_->torque = 0.0;
  ASSERT_TRUE(runUntil([&] {
    return commandingIn(kKrlStrategyJointImpedance) &&
           node_->state().hold_reason == HoldReason::kNone;
  }, 4000));
  cycles(200);
  for (double k : krc_->impedance().stiffness) EXPECT_EQ(k, 300.0);
}

// The guided external-torque sign check (docs/real-robot.md step 5, kitt-fri --sign-check down):
// kitt-fri stays in monitor mode until the flange is pushed down; with the right sign it then
// engages, with the wrong one it never does, even after the push.
class SignCheckEmulatorTest : public ::testing::TestWithParam<double> {};

TEST_P(SignCheckEmulatorTest, CommandModeOnlyAfterAPushWithTheRightSign) {
  lcm::LCM lcm("memq://");
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  DriverParams params = DriverParams::fromModel(model);
  params.ext_torque_sign = GetParam();  // the KRC's torques are kitt's convention: +1 is right
  SimplePlant plant(kHome, 0.0);
  harness::FriLockstepConfig config{.params = params, .simulated_clock = true};
  config.sign_check.enabled = true;  // down, 10 N for 0.5 s
  config.model = &model;
  harness::FriLockstep fri(lcm, plant, config);
  KrcEmulator& krc = fri.krc();
  fri.runUntil([] { return false; }, 1500);
  EXPECT_EQ(krc.state(), State::kMon) << "no command mode before the push";
  EXPECT_EQ(fri.node().signCheck().status, SignCheckStatus::kWaiting);
  EXPECT_EQ(fri.node().state().krl_request, kRequestNone);
  // The hand pushes the flange down with 20 N: tau_ext = J^T f.
  core::KinematicData data(model);
  core::JointVector q(7);
  for (int j = 0; j < 7; ++j) q(j) = kHome[static_cast<size_t>(j)];
  core::forwardKinematics(model, data, q);
  core::Jacobian6 J(6, 7);
  core::tipJacobian(model, data, J);
  core::Vector6 f = core::Vector6::Zero();
  f(2) = -20.0;
  const core::JointVector tau = J.transpose() * f;
  JointArray push{};
  for (size_t j = 0; j < 7; ++j) push[j] = tau(static_cast<int>(j));
  plant.setExternalTorque(push);
  fri.runUntil([] { return false; }, 700);
  plant.setExternalTorque({});
  const bool right = GetParam() > 0;
  // The estimate of the push when the check decided: 20 N along "down" (against it if wrong).
  EXPECT_NEAR(fri.node().signCheck().along, right ? 20.0 : -20.0, 1e-3);
  EXPECT_EQ(fri.node().signCheck().status,
            right ? SignCheckStatus::kPassed : SignCheckStatus::kWrongSign);
  const bool engaged = fri.runUntil([&] { return krc.state() == State::kCmd; }, 1500);
  EXPECT_EQ(engaged, right);
  EXPECT_EQ(krc.stats().interpolation_errors, 0);
}

INSTANTIATE_TEST_SUITE_P(Sign, SignCheckEmulatorTest, ::testing::Values(1.0, -1.0),
                         [](const ::testing::TestParamInfo<double>& i) {
                           return i.param > 0 ? std::string("Right") : std::string("Wrong");
                         });

}  // namespace
}  // namespace kitt::fri
