// The driver step function against a scripted KRC (no sockets): mirroring, handshake, start
// guard, freshness, engage check, limits, step limit, torque trip, sequence handling, clock.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "kitt/codec/codec.hpp"
#include "kitt/core/check.hpp"
#include "kitt/fri/driver.hpp"
#include "kitt/test/allocation_counter.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::fri {
namespace {

constexpr double kCycle = 0.001;

core::KinematicModel lwr() {
  return core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
}

// A scripted KRC: produces measurement datagrams and applies answers like a KRC in position
// mode (in CMD the answer becomes the set-point; the offset is set-point - interpolator).
struct ScriptedKrc {
  MsrData msr{};
  uint16_t seq = 0;
  double t = 100.0;
  int64_t host_us = 5'000'000;
  double ipo[kNumJoints] = {0, 0.85, 0, -1.6, 0, 0.7, 0};
  double setpoint[kNumJoints] = {0, 0.85, 0, -1.6, 0, 0.7, 0};
  double msr_offset[kNumJoints] = {};  // measured - set-point (an arm moved by hand)

  ScriptedKrc() {
    msr.intf.desired_msr_sample_time = static_cast<float>(kCycle);
    msr.intf.desired_cmd_sample_time = static_cast<float>(kCycle);
    msr.intf.safety_limits = 1.0f;
    msr.robot.control = static_cast<uint16_t>(Control::kPosition);
    msr.krl.int_data[kKrlStrategySlot - 1] = kKrlStrategyPosition;  // the KRL program's report
    setState(State::kMon, Quality::kPerfect, 0);
  }
  void setState(State s, Quality q, uint16_t power) {
    msr.intf.state = static_cast<uint16_t>(s);
    msr.intf.quality = static_cast<uint16_t>(q);
    msr.robot.power = power;
  }
  const MsrData& next() {
    ++seq;
    t += kCycle;
    host_us += 1000;
    stampMeasurementHeader(msr, seq, 0);
    msr.intf.timestamp = static_cast<float>(t);
    for (int j = 0; j < kNumJoints; ++j) {
      msr.data.msr_jnt_pos[j] = static_cast<float>(setpoint[j] + msr_offset[j]);
      msr.data.cmd_jnt_pos[j] = static_cast<float>(ipo[j]);
      msr.data.cmd_jnt_pos_fri_offset[j] = static_cast<float>(setpoint[j] - ipo[j]);
    }
    return msr;
  }
  // The KRL program in strategy 10 or 30 (what it reports and robot.control).
  void setStrategy(int32_t strategy) {
    msr.krl.int_data[kKrlStrategySlot - 1] = strategy;
    msr.robot.control = static_cast<uint16_t>(
        strategy == kKrlStrategyJointImpedance ? Control::kJointImpedance : Control::kPosition);
  }
  void apply(const CmdData& answer) {
    if (toState(msr.intf.state) != State::kCmd) return;
    for (int j = 0; j < kNumJoints; ++j) setpoint[j] = static_cast<double>(answer.cmd.jnt_pos[j]);
  }
};

class DriverTest : public ::testing::Test {
 protected:
  DriverTest() : model_(lwr()), params_(DriverParams::fromModel(model_)) {
    params_.start_guard = 0.05;
    params_.quality_settle = 0.01;
  }

  StepStatus cycle() {
    const MsrData& m = krc_.next();
    DriverInput in;
    in.host_time_us = krc_.host_us;
    in.msr = &m;
    const StepStatus s = step(params_, in, state_, out_);
    krc_.apply(out_.answer);
    return s;
  }
  // Command echoing the last published status, at positions q.
  Admission command(const core::JointVector& q) {
    core::JointCommand cmd;
    cmd.resize(kNumJoints);
    cmd.utime = out_.status.utime;
    cmd.has_position = true;
    cmd.q = q;
    return admitCommand(params_, codec::DecodeStatus::kOk, cmd, state_);
  }
  core::JointVector home() const {
    core::JointVector q(kNumJoints);
    q << 0, 0.85, 0, -1.6, 0, 0.7, 0;
    return q;
  }
  void enterCommandMode() {
    krc_.setState(State::kCmd, Quality::kPerfect, kAllDrives);
    for (int i = 0; i < 60; ++i) cycle();  // past the start guard
  }
  double sent(int j) const { return static_cast<double>(out_.answer.cmd.jnt_pos[j]); }
  double sentStiffness(int j) const { return static_cast<double>(out_.answer.cmd.jnt_stiffness[j]); }
  double sentDamping(int j) const { return static_cast<double>(out_.answer.cmd.jnt_damping[j]); }
  double sentTorque(int j) const { return static_cast<double>(out_.answer.cmd.add_jnt_trq[j]); }
  int32_t request() const { return out_.answer.krl.int_data[kKrlRequestSlot - 1]; }
  // An impedance command echoing the last published status, the same values on every joint.
  Admission impedance(double k, double d, double tau, int32_t strategy = kKrlStrategyJointImpedance) {
    ImpedanceCommand cmd;
    cmd.utime = out_.status.utime;
    cmd.strategy = strategy;
    cmd.stiffness.setConstant(k);
    cmd.damping.setConstant(d);
    cmd.torque.setConstant(tau);
    return admitImpedance(params_, true, cmd, state_);
  }
  // Strategy 30 on both sides, in command mode past the start guard.
  void enterImpedanceMode() {
    params_.strategy = kKrlStrategyJointImpedance;
    krc_.setStrategy(kKrlStrategyJointImpedance);
    enterCommandMode();
  }
  // One cycle with a fresh position command at the KRC's set-point and, if k >= 0, a fresh
  // impedance command (k, d, tau) before it.
  void followCycle(double k, double d = 0.7, double tau = 0.0) {
    core::JointVector q(kNumJoints);
    for (int j = 0; j < kNumJoints; ++j) q(j) = krc_.setpoint[j];
    command(q);
    if (k >= 0.0) impedance(k, d, tau);
    cycle();
  }

  core::KinematicModel model_;
  DriverParams params_;
  DriverState state_;
  DriverOutput out_;
  ScriptedKrc krc_;
};

TEST_F(DriverTest, ParamsComeFromTheUrdfAndValidate) {
  EXPECT_NEAR(params_.upper(0), 2.967059728, 1e-9);
  EXPECT_NEAR(params_.velocity_limit(6), 3.211405824, 1e-9);
  EXPECT_NEAR(params_.ext_torque_limit(0), 0.4 * 176.0, 1e-9);
  EXPECT_NO_THROW(params_.validate());
  DriverParams bad = params_;
  bad.velocity_scale = 1.5;
  KITT_EXPECT_THROW_MSG(bad.validate(), "velocity_scale = 1.5");
  bad = params_;
  bad.ext_torque_sign = 0.5;
  KITT_EXPECT_THROW_MSG(bad.validate(), "ext_torque_sign");
  bad = params_;
  bad.min_start_quality = Quality::kUnacceptable;
  KITT_EXPECT_THROW_MSG(bad.validate(), "min_start_quality");
  KITT_EXPECT_THROW_MSG(DriverParams::fromModel(model_, 0.0), "ext_torque_fraction");
}

TEST_F(DriverTest, MonitorModeMirrorsTheSetPointAndRequestsStartOnceQualitySettles) {
  krc_.ipo[2] = 0.3;
  krc_.setpoint[2] = 0.31;  // an FRI offset of 0.01 rad
  krc_.setState(State::kMon, Quality::kOk, 0);
  cycle();
  EXPECT_FLOAT_EQ(out_.answer.cmd.jnt_pos[2], 0.31f);
  EXPECT_EQ(out_.answer.cmd.cmd_flags, flags::kJntPos);
  EXPECT_EQ(out_.hold_reason, HoldReason::kNotCommandMode);
  EXPECT_EQ(out_.answer.krl.int_data[kKrlRequestSlot - 1], kRequestNone);
  EXPECT_EQ(out_.answer.krl.int_data[kKrlStrategySlot - 1], kKrlStrategyPosition);
  krc_.setState(State::kMon, Quality::kPerfect, 0);
  for (int i = 0; i < 5; ++i) cycle();
  EXPECT_EQ(out_.answer.krl.int_data[kKrlRequestSlot - 1], kRequestNone) << "not settled yet";
  for (int i = 0; i < 10; ++i) cycle();
  EXPECT_EQ(out_.answer.krl.int_data[kKrlRequestSlot - 1], kRequestStart);
  // A quality drop restarts the settle window.
  krc_.setState(State::kMon, Quality::kBad, 0);
  cycle();
  EXPECT_EQ(out_.answer.krl.int_data[kKrlRequestSlot - 1], kRequestNone);
  // Shutdown asks for friStop.
  requestShutdown(state_);
  cycle();
  EXPECT_EQ(out_.answer.krl.int_data[kKrlRequestSlot - 1], kRequestStop);
}

TEST_F(DriverTest, MonitorOnlyNeverRequestsStart) {
  params_.auto_command = false;
  for (int i = 0; i < 100; ++i) cycle();
  EXPECT_EQ(out_.answer.krl.int_data[kKrlRequestSlot - 1], kRequestNone);
}

TEST_F(DriverTest, DrivesOffInCommandModeMirrors) {
  krc_.setState(State::kCmd, Quality::kPerfect, 0x3F);  // drive A7 off
  for (int i = 0; i < 60; ++i) cycle();
  core::JointVector q = home();
  q(0) += 0.001;
  EXPECT_EQ(command(q), Admission::kAccepted);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kDrivesOff);
  EXPECT_FLOAT_EQ(out_.answer.cmd.jnt_pos[0], 0.0f);
  krc_.setState(State::kCmd, Quality::kPerfect, kAllDrives);
  krc_.msr.robot.error = 0x01;
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kDrivesOff);
}

TEST_F(DriverTest, StartGuardIgnoresEarlyCommands) {
  krc_.setState(State::kCmd, Quality::kPerfect, kAllDrives);
  cycle();
  core::JointVector q = home();
  q(0) += 0.0005;
  EXPECT_EQ(command(q), Admission::kGuarded);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNoCommand);
  EXPECT_EQ(sent(0), 0.0);
  for (int i = 0; i < 60; ++i) cycle();
  EXPECT_EQ(command(q), Admission::kAccepted);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  EXPECT_NEAR(sent(0), 0.0005, 1e-6);
  EXPECT_GE(state_.counters.commands_guarded, 1);
}

TEST_F(DriverTest, CommandsMustEchoARecentStatus) {
  enterCommandMode();
  core::JointCommand cmd;
  cmd.resize(kNumJoints);
  cmd.has_position = true;
  cmd.q = home();
  cmd.utime = out_.status.utime + 12345;  // never published
  EXPECT_EQ(admitCommand(params_, codec::DecodeStatus::kOk, cmd, state_), Admission::kStale);
  const int64_t old = out_.status.utime;
  for (int i = 0; i < kEchoHistory + 1; ++i) cycle();
  cmd.utime = old;  // published, but too long ago
  EXPECT_EQ(admitCommand(params_, codec::DecodeStatus::kOk, cmd, state_), Admission::kStale);
  EXPECT_EQ(state_.counters.commands_stale, 2);
}

TEST_F(DriverTest, AFreshCommandIsFollowedAndAStaleOneHolds) {
  enterCommandMode();
  core::JointVector q = home();
  q(3) += 0.0005;
  ASSERT_EQ(command(q), Admission::kAccepted);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  EXPECT_FALSE(out_.holding);
  EXPECT_NEAR(sent(3), -1.6 + 0.0005, 1e-6);
  // No new command: after command_timeout of robot time the driver holds at the KRC set-point.
  for (int i = 0; i < 19; ++i) cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  cycle();
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNoCommand);
  EXPECT_NEAR(sent(3), krc_.setpoint[3], 1e-7);
  EXPECT_EQ(state_.counters.commands_stale, 1);
  EXPECT_EQ(state_.counters.hold_events, 1);
}

TEST_F(DriverTest, RejectedCommandsAreCounted) {
  enterCommandMode();
  kitt::lwr_command_t msg;
  msg.utime = out_.status.utime;
  msg.num_joints = 7;
  msg.joint_position.assign(7, 0.0);
  msg.joint_position[2] = std::nan("");
  msg.num_torques = 0;
  core::JointCommand cmd;
  codec::DecodeStatus ds = codec::decodeCommand(msg, kNumJoints, cmd);
  EXPECT_EQ(admitCommand(params_, ds, cmd, state_), Admission::kRejected);
  msg.joint_position.assign(6, 0.0);
  msg.num_joints = 6;
  ds = codec::decodeCommand(msg, kNumJoints, cmd);
  EXPECT_EQ(admitCommand(params_, ds, cmd, state_), Admission::kRejected);
  // Torques only: not a position command.
  msg.num_joints = 0;
  msg.joint_position.clear();
  msg.num_torques = 7;
  msg.joint_torque.assign(7, 1.0);
  ds = codec::decodeCommand(msg, kNumJoints, cmd);
  ASSERT_EQ(ds, codec::DecodeStatus::kOk);
  EXPECT_EQ(admitCommand(params_, ds, cmd, state_), Admission::kRejected);
  EXPECT_EQ(state_.counters.commands_rejected, 3);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNoCommand);
}

TEST_F(DriverTest, StepIsLimitedPerCycleFromTheKrcSetPoint) {
  enterCommandMode();
  core::JointVector q = home();
  // Ramp the command by more than one step per cycle: each answer moves by at most one step.
  const double step0 = maxStep(params_, 0, kCycle);
  double previous = krc_.setpoint[0];
  for (int i = 1; i <= 30; ++i) {
    q(0) = 0.004 * i;
    ASSERT_EQ(command(q), Admission::kAccepted) << i;
    cycle();
    EXPECT_LE(std::fabs(sent(0) - previous), step0 + 1e-6) << i;
    previous = sent(0);
  }
  EXPECT_GT(previous, 0.02);
  EXPECT_GE(state_.counters.commands_step_limited, 1);
}

TEST_F(DriverTest, LostAnswersDoNotAddUpToALargerStep) {
  enterCommandMode();
  core::JointVector q = home();
  const double step0 = maxStep(params_, 0, kCycle);
  for (int i = 1; i <= 20; ++i) {
    q(0) = 0.01 * i;
    ASSERT_EQ(command(q), Admission::kAccepted);
    const MsrData& m = krc_.next();
    DriverInput in{krc_.host_us, &m};
    step(params_, in, state_, out_);
    const double before = krc_.setpoint[0];
    if (i % 3 != 0) krc_.apply(out_.answer);  // every third answer is lost
    EXPECT_LE(std::fabs(krc_.setpoint[0] - before), step0 + 1e-6);
    EXPECT_LE(std::fabs(sent(0) - before), step0 + 1e-6);
  }
}

TEST_F(DriverTest, FarCommandsAreNotFollowed) {
  enterCommandMode();
  core::JointVector q = home();
  q(1) += 0.3;
  ASSERT_EQ(command(q), Admission::kAccepted);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNotEngaged);
  EXPECT_FLOAT_EQ(out_.answer.cmd.jnt_pos[1], 0.85f);
  EXPECT_EQ(state_.counters.commands_far, 1);
  // A command near the hold engages.
  q(1) = 0.85 + 0.01;
  ASSERT_EQ(command(q), Admission::kAccepted);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
}

TEST_F(DriverTest, CommandsClampToLimitsWithMargin) {
  // Start near the upper limit of A1 and command beyond it.
  for (double& v : krc_.ipo) v = 0;
  for (double& v : krc_.setpoint) v = 0;
  krc_.ipo[0] = krc_.setpoint[0] = params_.upper(0) - params_.limit_margin - 0.01;
  enterCommandMode();
  core::JointVector q = core::JointVector::Zero(kNumJoints);
  q(0) = krc_.setpoint[0] + 0.04;  // beyond the margin, within the engage tolerance
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(command(q), Admission::kAccepted);
    cycle();
  }
  EXPECT_NEAR(sent(0), params_.upper(0) - params_.limit_margin, 1e-6);
  EXPECT_EQ(state_.counters.commands_clamped, 100);
}

TEST_F(DriverTest, ExternalTorqueTripHoldsAndReleases) {
  enterCommandMode();
  core::JointVector q = home();
  ASSERT_EQ(command(q), Admission::kAccepted);
  cycle();
  ASSERT_EQ(out_.hold_reason, HoldReason::kNone);
  krc_.msr.data.est_ext_jnt_trq[5] = static_cast<float>(-params_.ext_torque_limit(5) - 1.0);
  q(5) += 0.005;
  ASSERT_EQ(command(q), Admission::kAccepted);
  cycle();  // one datagram above the limit: debounced, still following
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  const double held = sent(5);
  ASSERT_EQ(command(q), Admission::kAccepted);
  cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kExtTorqueTrip);
  EXPECT_EQ(state_.counters.ext_torque_trips, 1);
  EXPECT_EQ(state_.counters.hold_events, 1);
  EXPECT_NEAR(sent(5), held, 1e-6);
  // Below the limit but above half of it: still tripped.
  krc_.msr.data.est_ext_jnt_trq[5] = static_cast<float>(0.6 * params_.ext_torque_limit(5));
  for (int i = 0; i < 1100; ++i) {
    ASSERT_EQ(command(q), Admission::kAccepted);
    cycle();
  }
  EXPECT_EQ(out_.hold_reason, HoldReason::kExtTorqueTrip);
  // Below half for trip_release: released, the controller re-engages.
  krc_.msr.data.est_ext_jnt_trq[5] = 0.0f;
  for (int i = 0; i < 990; ++i) {
    ASSERT_EQ(command(q), Admission::kAccepted);
    cycle();
  }
  EXPECT_EQ(out_.hold_reason, HoldReason::kExtTorqueTrip);
  for (int i = 0; i < 20; ++i) {
    ASSERT_EQ(command(q), Admission::kAccepted);
    cycle();
  }
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  EXPECT_EQ(state_.counters.ext_torque_trips, 1);
}

TEST_F(DriverTest, LatchedTripNeverReleases) {
  params_.trip_release = 0.0;
  enterCommandMode();
  krc_.msr.data.est_ext_jnt_trq[0] = 100.0f;
  cycle();
  cycle();
  krc_.msr.data.est_ext_jnt_trq[0] = 0.0f;
  for (int i = 0; i < 3000; ++i) {
    ASSERT_EQ(command(home()), Admission::kAccepted);
    cycle();
  }
  EXPECT_EQ(out_.hold_reason, HoldReason::kExtTorqueTrip);
}

TEST_F(DriverTest, DuplicatesAndLateDatagramsRepeatTheLastAnswer) {
  enterCommandMode();
  const MsrData m1 = krc_.next();
  DriverInput in{krc_.host_us, &m1};
  ASSERT_EQ(step(params_, in, state_, out_), StepStatus::kAnswered);
  const CmdData first = out_.answer;
  const int64_t utime = out_.status.utime;
  EXPECT_EQ(step(params_, in, state_, out_), StepStatus::kRepeated);
  EXPECT_EQ(std::memcmp(&first, &out_.answer, sizeof(CmdData)), 0);
  krc_.next();
  const MsrData m3 = krc_.next();  // seq + 2: one lost
  DriverInput in3{krc_.host_us, &m3};
  ASSERT_EQ(step(params_, in3, state_, out_), StepStatus::kAnswered);
  EXPECT_GT(out_.status.utime, utime);
  EXPECT_EQ(step(params_, in, state_, out_), StepStatus::kRepeated);  // m1 again, now late
  EXPECT_EQ(state_.counters.datagrams_duplicate, 1);
  EXPECT_EQ(state_.counters.datagrams_late, 1);
  EXPECT_EQ(state_.counters.datagrams_lost, 1);
  EXPECT_EQ(state_.counters.resyncs, 0);
}

TEST_F(DriverTest, ImplausibleDatagramsAreAnsweredWithThePreviousAnswer) {
  enterCommandMode();
  core::JointVector q = home();
  ASSERT_EQ(command(q), Admission::kAccepted);
  cycle();
  ASSERT_EQ(out_.hold_reason, HoldReason::kNone);
  const CmdData previous = out_.answer;
  auto expectImplausible = [&](MsrData m, const char* what) {
    DriverInput in{krc_.host_us, &m};
    const int64_t before = state_.counters.datagrams_implausible;
    EXPECT_EQ(step(params_, in, state_, out_), StepStatus::kRepeated) << what;
    EXPECT_EQ(state_.counters.datagrams_implausible, before + 1) << what;
    EXPECT_EQ(std::memcmp(&previous, &out_.answer, sizeof(CmdData)), 0) << what;
    state_.implausible_run = 0;  // each case on its own
  };
  MsrData m = krc_.next();
  m.intf.desired_cmd_sample_time = 0.05f;  // would make the step 50 times larger
  expectImplausible(m, "sample time changed");
  m = krc_.msr;
  m.head.send_seq_count = static_cast<uint16_t>(m.head.send_seq_count + 40);
  expectImplausible(m, "sequence disagrees with the timestamp");
  m = krc_.msr;
  m.intf.timestamp += 0.5f;
  expectImplausible(m, "timestamp jumps ahead");
  m = krc_.msr;
  m.data.msr_jnt_pos[2] += 0.5f;
  expectImplausible(m, "measured joint jumps");
  m = krc_.msr;
  m.data.cmd_jnt_pos[3] += 0.003f;  // the KRC set-point three steps away from the last answer
  expectImplausible(m, "set-point far from the last answer");
  m = krc_.msr;
  m.head.send_seq_count = static_cast<uint16_t>(m.head.send_seq_count + 5000);
  expectImplausible(m, "sequence jump");
  // The unmodified datagram is fine.
  DriverInput in{krc_.host_us, &krc_.msr};
  EXPECT_EQ(step(params_, in, state_, out_), StepStatus::kAnswered);
  EXPECT_EQ(state_.counters.resyncs, 0);
}

TEST_F(DriverTest, ARunOfImplausibleDatagramsStartsANewSession) {
  enterCommandMode();
  krc_.seq = static_cast<uint16_t>(krc_.seq + 20000);  // a KRC whose counter jumped for good
  for (int i = 0; i < kImplausibleRun - 1; ++i) EXPECT_EQ(cycle(), StepStatus::kRepeated);
  EXPECT_EQ(cycle(), StepStatus::kAnswered);
  EXPECT_EQ(state_.counters.resyncs, 1);
  EXPECT_EQ(cycle(), StepStatus::kAnswered);
}

TEST_F(DriverTest, KrcRestartStartsANewSession) {
  enterCommandMode();
  ASSERT_EQ(command(home()), Admission::kAccepted);
  cycle();
  ASSERT_EQ(out_.hold_reason, HoldReason::kNone);
  // Restart: sequence and clock start again from zero, in monitor mode.
  krc_.seq = 0;
  krc_.t = 0.0;
  krc_.setState(State::kMon, Quality::kUnacceptable, 0);
  cycle();
  EXPECT_EQ(state_.counters.resyncs, 1);
  EXPECT_FALSE(state_.command_valid);
  // The start guard applies again.
  krc_.setState(State::kCmd, Quality::kPerfect, kAllDrives);
  cycle();
  EXPECT_EQ(command(home()), Admission::kGuarded);
  // A long silence in host time also starts a new session.
  krc_.host_us += 1'000'000;
  cycle();
  EXPECT_EQ(state_.counters.resyncs, 2);
}

TEST_F(DriverTest, UtimeIncreasesAndTracksTheRobotClock) {
  int64_t last = -1;
  for (int i = 0; i < 500; ++i) {
    cycle();
    EXPECT_GT(out_.status.utime, last);
    last = out_.status.utime;
  }
  // Host and robot clocks advance together here: the utime step is the cycle.
  const int64_t before = out_.status.utime;
  cycle();
  EXPECT_NEAR(static_cast<double>(out_.status.utime - before), 1000.0, 2.0);
}

TEST_F(DriverTest, RobotTimeStaysFineWhenTheFloatTimestampIsCoarse) {
  // At 40000 s the float32 timestamp has a resolution of ~4 ms; the reconstructed robot time
  // still advances by one cycle per datagram.
  krc_.t = 40000.0;
  cycle();
  const double t0 = state_.robot_time;
  for (int i = 0; i < 100; ++i) cycle();
  // (The period on the wire is float32 0.001f.)
  EXPECT_NEAR(state_.robot_time - t0, 100 * static_cast<double>(0.001f), 1e-9);
  EXPECT_EQ(state_.counters.resyncs, 0);
}

TEST_F(DriverTest, VelocityIsAFilteredFiniteDifference) {
  for (int i = 0; i < 300; ++i) {
    krc_.setpoint[1] += 0.5 * kCycle;  // 0.5 rad/s
    cycle();
  }
  EXPECT_NEAR(out_.status.qd(1), 0.5, 1e-3);
  EXPECT_NEAR(out_.status.qd(0), 0.0, 1e-9);
}

TEST_F(DriverTest, StatusCarriesTheContractFields) {
  krc_.ipo[4] = 0.2;
  krc_.setpoint[4] = 0.25;
  krc_.msr.data.msr_jnt_trq[4] = 3.5f;
  krc_.msr.data.est_ext_jnt_trq[4] = -1.25f;
  cycle();
  EXPECT_FLOAT_EQ(static_cast<float>(out_.status.q(4)), 0.25f);
  EXPECT_FLOAT_EQ(static_cast<float>(out_.status.q_cmd(4)), 0.25f);
  EXPECT_FLOAT_EQ(static_cast<float>(out_.status.q_ipo(4)), 0.2f);
  EXPECT_EQ(out_.status.tau(4), 3.5);
  EXPECT_EQ(out_.status.tau_ext(4), -1.25);
  params_.ext_torque_sign = -1.0;
  cycle();
  EXPECT_EQ(out_.status.tau_ext(4), 1.25);
}

TEST_F(DriverTest, StepAndAdmissionDoNotAllocate) {
  enterCommandMode();
  core::JointCommand cmd;
  cmd.resize(kNumJoints);
  cmd.has_position = true;
  cmd.q = home();
  test::AllocationCounter counter;
  for (int i = 0; i < 200; ++i) {
    cmd.utime = out_.status.utime;
    admitCommand(params_, codec::DecodeStatus::kOk, cmd, state_);
    cycle();
  }
  EXPECT_EQ(counter.allocations(), 0);
}

// ---- joint impedance (strategy 30) ----------------------------------------------------------

TEST_F(DriverTest, ImpedanceParamsValidateWithNamedFields) {
  params_.strategy = 20;
  KITT_EXPECT_THROW_MSG(params_.validate(), "strategy = 20");
  params_.strategy = kKrlStrategyJointImpedance;
  EXPECT_NO_THROW(params_.validate());
  DriverParams bad = params_;
  bad.impedance.hold_stiffness = 0.0;
  KITT_EXPECT_THROW_MSG(bad.validate(), "impedance.hold_stiffness = 0");
  bad = params_;
  bad.impedance.hold_stiffness = 3000.0;  // above max_stiffness
  KITT_EXPECT_THROW_MSG(bad.validate(), "impedance.hold_stiffness = 3000");
  bad = params_;
  bad.impedance.max_stiffness_rate = 0.0;
  KITT_EXPECT_THROW_MSG(bad.validate(), "impedance.max_stiffness_rate");
  bad = params_;
  bad.impedance.hold_damping = 1.5;
  KITT_EXPECT_THROW_MSG(bad.validate(), "impedance.hold_damping = 1.5");
  bad = params_;
  bad.impedance.max_torque(6) = -1.0;
  KITT_EXPECT_THROW_MSG(bad.validate(), "impedance.max_torque[6]");
  EXPECT_NEAR(params_.impedance.max_torque(0), 0.1 * 176.0, 1e-9);
  KITT_EXPECT_THROW_MSG(DriverParams::fromModel(model_, 0.4, 1.5), "torque_fraction");
}

TEST_F(DriverTest, JointImpedanceAnswersCarryTheFourFlagsAndTheHoldImpedanceInMonitorMode) {
  params_.strategy = kKrlStrategyJointImpedance;
  krc_.setStrategy(kKrlStrategyJointImpedance);
  krc_.setpoint[1] = 0.86;  // an FRI offset
  for (int i = 0; i < 20; ++i) cycle();
  EXPECT_EQ(out_.answer.cmd.cmd_flags, flags::kJntPos | flags::kJntTrq | flags::kJntStiff |
                                           flags::kJntDamp);
  EXPECT_EQ(out_.answer.krl.int_data[kKrlStrategySlot - 1], kKrlStrategyJointImpedance);
  EXPECT_EQ(request(), kRequestStart);
  EXPECT_FLOAT_EQ(out_.answer.cmd.jnt_pos[1], 0.86f) << "mirrored";
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_EQ(sentStiffness(j), params_.impedance.hold_stiffness);
    EXPECT_FLOAT_EQ(out_.answer.cmd.jnt_damping[j], 0.7f);
    EXPECT_EQ(sentTorque(j), 0.0);
  }
  EXPECT_EQ(out_.stiffness_min, 1000.0);
  EXPECT_EQ(out_.krl_strategy, kKrlStrategyJointImpedance);
}

TEST_F(DriverTest, FriStartWaitsUntilTheKrlProgramRunsTheWantedStrategy) {
  params_.strategy = kKrlStrategyJointImpedance;  // the KRL program still reports 10
  for (int i = 0; i < 40; ++i) cycle();
  EXPECT_EQ(request(), kRequestNone);
  EXPECT_EQ(out_.answer.krl.int_data[kKrlStrategySlot - 1], kKrlStrategyJointImpedance);
  EXPECT_EQ(out_.answer.cmd.cmd_flags, flags::kJntPos) << "flags follow robot.control";
  // The KRL program reports 30 but the KRC still runs position control: not yet.
  krc_.msr.krl.int_data[kKrlStrategySlot - 1] = kKrlStrategyJointImpedance;
  cycle();
  EXPECT_EQ(request(), kRequestNone);
  krc_.setStrategy(kKrlStrategyJointImpedance);
  cycle();
  EXPECT_EQ(request(), kRequestStart);
  EXPECT_EQ(out_.answer.cmd.cmd_flags, flags::kJointImpedance);
}

TEST_F(DriverTest, AnotherStrategyInCommandModeRequestsStopAndKeepsTheFlags) {
  enterCommandMode();  // strategy 10
  followCycle(-1.0);
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  EXPECT_EQ(request(), kRequestStart);
  ASSERT_EQ(impedance(0.0, 0.7, 0.0), Admission::kAccepted);
  EXPECT_EQ(state_.counters.strategy_changes, 1);
  for (int i = 0; i < 5; ++i) followCycle(-1.0);
  EXPECT_EQ(request(), kRequestStop);
  EXPECT_EQ(out_.answer.cmd.cmd_flags, flags::kJntPos) << "cmdFlags change in monitor mode only";
  EXPECT_EQ(out_.desired_strategy, kKrlStrategyJointImpedance);
  // Monitor mode, the KRL program switches; the driver asks for friStart again in 30.
  krc_.setState(State::kMon, Quality::kPerfect, 0);
  cycle();
  EXPECT_EQ(request(), kRequestNone);
  krc_.setStrategy(kKrlStrategyJointImpedance);
  for (int i = 0; i < 15; ++i) cycle();
  EXPECT_EQ(request(), kRequestStart);
  EXPECT_EQ(out_.answer.cmd.cmd_flags, flags::kJointImpedance);
  // Asking for 10 again counts a second change.
  ASSERT_EQ(impedance(1000.0, 0.7, 0.0, kKrlStrategyPosition), Admission::kAccepted);
  EXPECT_EQ(state_.counters.strategy_changes, 2);
  cycle();
  EXPECT_EQ(request(), kRequestNone) << "monitor mode, strategy 30 running, 10 wanted";
}

TEST_F(DriverTest, ImpedanceIsClampedToItsLimitsAndRateLimitedPerCycle) {
  enterImpedanceMode();
  const double k_step = params_.impedance.max_stiffness_rate * kCycle;  // 20 Nm/rad
  const double d_step = params_.impedance.max_damping_rate * kCycle;    // 0.01
  const double t_step = params_.impedance.max_torque_rate * kCycle;     // 0.2 Nm
  followCycle(5000.0, 1.5, 1000.0);  // each above its limit
  EXPECT_EQ(state_.counters.impedance_clamped, 1);
  EXPECT_EQ(state_.counters.impedance_rate_limited, 1);
  EXPECT_NEAR(sentStiffness(0), 1000.0 + k_step, 1e-3);
  EXPECT_NEAR(sentDamping(0), 0.7 + d_step, 1e-6);
  EXPECT_NEAR(sentTorque(0), t_step, 1e-6);
  for (int i = 0; i < 200; ++i) {
    const double k0 = sentStiffness(2);
    const double tau0 = sentTorque(6);
    followCycle(5000.0, 1.5, 1000.0);
    ASSERT_LE(std::fabs(sentStiffness(2) - k0), k_step + 1e-3);
    ASSERT_LE(std::fabs(sentTorque(6) - tau0), t_step + 1e-5);
  }
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_NEAR(sentStiffness(j), params_.impedance.max_stiffness, 1e-3);
    EXPECT_NEAR(sentDamping(j), 1.0, 1e-6);
    // The torque limit: 0.1 of the effort limits, reached at 0.2 Nm per cycle (A1: 17.6 Nm in
    // 88 cycles).
    EXPECT_NEAR(sentTorque(j), params_.impedance.max_torque(j), 1e-4);
  }
  EXPECT_EQ(state_.counters.impedance_clamped, 201) << "once per command";
  EXPECT_NEAR(out_.status.tau_cmd(0), sentTorque(0), 1e-5) << "LWR_STATUS carries the added torque";
}

TEST_F(DriverTest, ZeroStiffnessFollowsAndAStoppedControllerIsCaughtWhereTheArmIs) {
  enterImpedanceMode();
  for (int i = 0; i < 80; ++i) followCycle(0.0, 0.0, 0.0);
  EXPECT_EQ(out_.stiffness_max, 0.0) << "gravity compensation after 50 cycles of ramp";
  EXPECT_EQ(out_.damping_max, 0.0);
  // The hand moves joint 4 by 0.05 rad in 50 cycles; the controller follows the measured arm.
  for (int i = 0; i < 50; ++i) {
    krc_.msr_offset[3] += 0.001;
    followCycle(0.0, 0.0, 0.0);
  }
  const double held = krc_.setpoint[3] + krc_.msr_offset[3];
  // The controller stops: after the command age limit the driver holds.
  for (int i = 0; i < 25; ++i) cycle();
  EXPECT_EQ(out_.hold_reason, HoldReason::kNoCommand);
  EXPECT_TRUE(state_.hold_latched);
  EXPECT_NEAR(state_.hold_position(3), held, 2.5e-3) << "the measured position at the hold";
  // The stiffness rises to the hold value at its rate, never limp; the set-point goes to the
  // latched position within the step limit.
  for (int i = 0; i < 60; ++i) cycle();
  for (int j = 0; j < kNumJoints; ++j) EXPECT_EQ(sentStiffness(j), 1000.0);
  EXPECT_NEAR(sent(3), state_.hold_position(3), 1e-6);
}

TEST_F(DriverTest, WithoutAFreshImpedanceCommandTheStiffnessReturnsToTheHoldValue) {
  enterImpedanceMode();
  for (int i = 0; i < 60; ++i) followCycle(0.0, 0.2, 0.0);
  EXPECT_EQ(out_.stiffness_max, 0.0);
  // Positions keep coming, impedance commands stop: the driver follows at the hold impedance.
  for (int i = 0; i < 25; ++i) followCycle(-1.0);
  EXPECT_EQ(out_.hold_reason, HoldReason::kNone);
  EXPECT_GT(out_.stiffness_min, 0.0);
  for (int i = 0; i < 60; ++i) followCycle(-1.0);
  EXPECT_EQ(out_.stiffness_min, 1000.0);
  EXPECT_NEAR(out_.damping_max, 0.7, 1e-9);
}

TEST_F(DriverTest, AJointOutsideItsShrunkLimitsIsNotLeftAtZeroStiffness) {
  enterImpedanceMode();
  for (int i = 0; i < 60; ++i) followCycle(0.0, 0.0, 0.0);
  // The hand pushes joint 1 to within the margin of its upper limit (2.967 rad).
  const double target = params_.upper(0) - 0.5 * params_.limit_margin;
  while (krc_.setpoint[0] + krc_.msr_offset[0] < target) {
    krc_.msr_offset[0] += 0.005;
    followCycle(0.0, 0.0, 0.0);
  }
  for (int i = 0; i < 60; ++i) followCycle(0.0, 0.0, 0.0);
  EXPECT_EQ(sentStiffness(0), params_.impedance.hold_stiffness);
  EXPECT_EQ(sentStiffness(1), 0.0) << "the other joints stay free";
  EXPECT_LE(sent(0), params_.upper(0) - params_.limit_margin + 1e-6) << "set-point inside";
}

TEST_F(DriverTest, BadImpedanceCommandsAreRejectedAndCounted) {
  params_.strategy = kKrlStrategyJointImpedance;
  krc_.setStrategy(kKrlStrategyJointImpedance);
  cycle();
  EXPECT_EQ(impedance(0.0, 0.7, 0.0), Admission::kGuarded);
  enterCommandMode();
  EXPECT_EQ(impedance(std::nan(""), 0.7, 0.0), Admission::kRejected);
  EXPECT_EQ(impedance(0.0, 0.7, std::numeric_limits<double>::infinity()), Admission::kRejected);
  EXPECT_EQ(impedance(0.0, 0.7, 0.0, kKrlStrategyCartImpedance), Admission::kRejected);
  ImpedanceCommand cmd;
  cmd.utime = out_.status.utime;
  EXPECT_EQ(admitImpedance(params_, false, cmd, state_), Admission::kRejected);
  cmd.utime = 12345;  // echoes no status
  EXPECT_EQ(admitImpedance(params_, true, cmd, state_), Admission::kStale);
  const Counters& c = state_.counters;
  EXPECT_EQ(c.impedance_received, 6);
  EXPECT_EQ(c.impedance_rejected, 4);
  EXPECT_EQ(c.impedance_stale, 1);
  EXPECT_EQ(c.impedance_guarded, 1);
  EXPECT_EQ(c.impedance_accepted, 0);
  EXPECT_EQ(state_.desired_strategy, kKrlStrategyJointImpedance) << "a rejected command changes nothing";
  for (int j = 0; j < kNumJoints; ++j) EXPECT_EQ(sentStiffness(j), 1000.0);
}

TEST_F(DriverTest, ImpedanceStepAndAdmissionDoNotAllocate) {
  enterImpedanceMode();
  core::JointCommand cmd;
  cmd.resize(kNumJoints);
  cmd.has_position = true;
  ImpedanceCommand imp;
  imp.strategy = kKrlStrategyJointImpedance;
  test::AllocationCounter counter;
  for (int i = 0; i < 300; ++i) {
    cmd.utime = out_.status.utime;
    for (int j = 0; j < kNumJoints; ++j) cmd.q(j) = krc_.setpoint[j];
    admitCommand(params_, codec::DecodeStatus::kOk, cmd, state_);
    imp.utime = out_.status.utime;
    imp.stiffness.setConstant(i < 150 ? 0.0 : 3000.0);
    admitImpedance(params_, true, imp, state_);
    cycle();
  }
  for (int i = 0; i < 100; ++i) cycle();  // the hold
  EXPECT_EQ(counter.allocations(), 0);
  EXPECT_EQ(state_.counters.impedance_accepted, 300);
}

}  // namespace
}  // namespace kitt::fri
