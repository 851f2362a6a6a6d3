// The driver step function against a scripted KRC (no sockets): mirroring, handshake, start
// guard, freshness, engage check, limits, step limit, torque trip, sequence handling, clock.

#include <gtest/gtest.h>

#include <cmath>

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
      msr.data.msr_jnt_pos[j] = static_cast<float>(setpoint[j]);
      msr.data.cmd_jnt_pos[j] = static_cast<float>(ipo[j]);
      msr.data.cmd_jnt_pos_fri_offset[j] = static_cast<float>(setpoint[j] - ipo[j]);
    }
    return msr;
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

}  // namespace
}  // namespace kitt::fri
