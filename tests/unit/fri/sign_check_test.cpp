// The guided external-torque sign check (drivers/fri/include/kitt/fri/sign_check.hpp) on the LWR
// model: the push must reach the force along the direction for the hold time; weaker, sideways
// and short pushes decide nothing; the decision is latched; bad settings are named. And the
// driver's handshake while the check has not passed: no friStart, friStop in command mode.

#include <gtest/gtest.h>

#include <string>

#include "kitt/core/check.hpp"
#include "kitt/fri/driver.hpp"
#include "kitt/fri/sign_check.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::fri {
namespace {

class SignCheckTest : public ::testing::Test {
 protected:
  SignCheckTest()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")),
        data_(model_),
        J_(6, 7),
        q_(7) {
    q_ << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
    params_.enabled = true;  // down, 10 N, 0.5 s
  }
  // tau_ext = J^T f for force @p f_W (N) at the flange.
  core::JointVector torques(const core::Vector3& f_W) {
    core::KinematicData d(model_);
    core::forwardKinematics(model_, d, q_);
    core::Jacobian6 J(6, 7);
    core::tipJacobian(model_, d, J);
    core::Vector6 w = core::Vector6::Zero();
    w.head<3>() = f_W;
    return J.transpose() * w;
  }
  // @p seconds of 1 ms steps with force @p f_W; the last status.
  SignCheckStatus push(const core::Vector3& f_W, double seconds) {
    const core::JointVector tau = torques(f_W);
    SignCheckStatus s = SignCheckStatus::kOff;
    const int steps = static_cast<int>(seconds * 1000.0 + 0.5);
    for (int i = 0; i < steps; ++i) {
      s = signCheckStep(params_, model_, data_, J_, q_, tau, t_, state_);
      t_ += 0.001;
    }
    return s;
  }

  core::KinematicModel model_;
  core::KinematicData data_;
  core::Jacobian6 J_;
  core::JointVector q_;
  SignCheckParams params_;
  SignCheckState state_;
  double t_ = 10.0;
};

TEST_F(SignCheckTest, APushDownWithTheRightSignPassesAfterTheHoldTime) {
  EXPECT_EQ(push(core::Vector3::Zero(), 1.0), SignCheckStatus::kWaiting);
  EXPECT_EQ(push(core::Vector3(0, 0, -20), 0.45), SignCheckStatus::kWaiting) << "not held yet";
  EXPECT_NEAR(state_.along, 20.0, 1e-3);
  EXPECT_EQ(push(core::Vector3(0, 0, -20), 0.1), SignCheckStatus::kPassed);
  EXPECT_EQ(push(core::Vector3(0, 0, 20), 1.0), SignCheckStatus::kPassed) << "latched";
}

TEST_F(SignCheckTest, TheWrongSignIsLatched) {
  // What a flipped --ext-torque-sign publishes for the same push down: -J^T f.
  EXPECT_EQ(push(core::Vector3(0, 0, 20), 0.6), SignCheckStatus::kWrongSign);
  EXPECT_EQ(push(core::Vector3(0, 0, -20), 2.0), SignCheckStatus::kWrongSign);
}

TEST_F(SignCheckTest, WeakSidewaysAndShortPushesDecideNothing) {
  EXPECT_EQ(push(core::Vector3(0, 0, -8), 2.0), SignCheckStatus::kWaiting) << "below 10 N";
  EXPECT_EQ(push(core::Vector3(25, 0, 0), 2.0), SignCheckStatus::kWaiting) << "sideways";
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(push(core::Vector3(0, 0, -20), 0.3), SignCheckStatus::kWaiting) << "short " << k;
    EXPECT_EQ(push(core::Vector3::Zero(), 0.1), SignCheckStatus::kWaiting);
  }
  core::JointVector nan_tau = torques(core::Vector3(0, 0, -20));
  nan_tau(2) = std::nan("");
  EXPECT_EQ(signCheckStep(params_, model_, data_, J_, q_, nan_tau, t_, state_),
            SignCheckStatus::kWaiting);
}

TEST_F(SignCheckTest, SettingsAreNamed) {
  EXPECT_EQ(SignCheckParams::directionFromName("up"), core::Vector3(0, 0, 1));
  EXPECT_EQ(SignCheckParams::directionFromName("-y"), core::Vector3(0, -1, 0));
  KITT_EXPECT_THROW_MSG(SignCheckParams::directionFromName("sideways"), "--sign-check = 'sideways'");
  params_.force = 0.0;
  KITT_EXPECT_THROW_MSG(params_.validate(), "--sign-check-force = 0");
  params_.force = 10.0;
  params_.hold = 20.0;
  KITT_EXPECT_THROW_MSG(params_.validate(), "--sign-check-hold = 20");
  SignCheckParams off;
  EXPECT_EQ(signCheckStep(off, model_, data_, J_, q_, torques(core::Vector3::Zero()), 0.0, state_),
            SignCheckStatus::kOff);
}

TEST(SignCheckHandshake, NoFriStartWhileBlockedAndFriStopInCommandMode) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  DriverParams params = DriverParams::fromModel(model);
  params.quality_settle = 0.01;
  DriverState state;
  state.start_blocked = true;
  DriverOutput out;
  MsrData msr{};
  msr.intf.desired_msr_sample_time = 0.001f;
  msr.intf.desired_cmd_sample_time = 0.001f;
  msr.intf.state = static_cast<uint16_t>(State::kMon);
  msr.intf.quality = static_cast<uint16_t>(Quality::kPerfect);
  msr.robot.control = static_cast<uint16_t>(Control::kPosition);
  msr.krl.int_data[kKrlStrategySlot - 1] = kKrlStrategyPosition;
  const float q0[7] = {0.0f, 0.85f, 0.0f, -1.6f, 0.0f, 0.7f, 0.0f};
  for (int j = 0; j < 7; ++j) msr.data.msr_jnt_pos[j] = msr.data.cmd_jnt_pos[j] = q0[j];
  int64_t host = 1'000'000;
  auto cycle = [&](int k) {
    for (int i = 0; i < k; ++i) {
      ++msr.head.send_seq_count;
      msr.intf.timestamp += 0.001f;
      host += 1000;
      step(params, DriverInput{host, &msr}, state, out);
    }
  };
  cycle(100);
  EXPECT_EQ(out.answer.krl.int_data[kKrlRequestSlot - 1], kRequestNone);
  state.start_blocked = false;
  cycle(20);  // the quality settle window starts when the check passes
  EXPECT_EQ(out.answer.krl.int_data[kKrlRequestSlot - 1], kRequestStart);
  msr.intf.state = static_cast<uint16_t>(State::kCmd);
  state.start_blocked = true;
  cycle(1);
  EXPECT_EQ(out.answer.krl.int_data[kKrlRequestSlot - 1], kRequestStop);
}

}  // namespace
}  // namespace kitt::fri
