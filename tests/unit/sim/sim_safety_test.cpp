// The driver's safety rules in the simulator: start-up guard, stale commands, hold when commands
// stop, clamping to position and velocity (and effort) limits, and rejection of bad commands,
// each counted.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "kitt/sim/simulator.hpp"
#include "kitt/test/sim_test_util.hpp"

namespace kitt::sim {
namespace {

using core::JointVector;
using testing::lwrHome;
using testing::lwrModel;
using testing::passGuard;
using testing::positionInput;
using testing::torqueInput;

class SimSafety : public ::testing::Test {
 protected:
  core::KinematicModel model_ = lwrModel();
};

TEST_F(SimSafety, CommandsInsideTheStartGuardAreIgnoredAndCounted) {
  Simulator sim(model_, lwrHome());
  JointVector away = lwrHome();
  away(0) += 0.2;
  int guarded = 0;
  while (sim.utime() < 250000) {
    const SimOutput& out = sim.step(positionInput(sim, away));
    EXPECT_EQ(out.command, CommandOutcome::kGuarded);
    ++guarded;
  }
  EXPECT_EQ(sim.output().counters.guarded, guarded);
  EXPECT_EQ(sim.output().counters.accepted, 0);
  EXPECT_TRUE(sim.output().holding);
  EXPECT_LT((sim.output().status.q - lwrHome()).cwiseAbs().maxCoeff(), 1e-9);
  // After the guard the same command is accepted (velocity-clamped toward the target).
  const SimOutput& out = sim.step(positionInput(sim, away));
  EXPECT_EQ(out.command, CommandOutcome::kClamped);
  EXPECT_FALSE(out.holding);
}

TEST_F(SimSafety, PositionCommandsAreClampedToPositionAndVelocityLimits) {
  Simulator sim(model_, lwrHome());
  passGuard(sim);
  const int64_t clamped0 = sim.output().counters.clamped;
  // Far beyond the upper limit of A2: clamped to the limit, and per cycle to v_max dt.
  JointVector q_cmd = sim.output().status.q;
  q_cmd(1) = 5.0;
  const double v_max = model_.jointLimits(1).velocity;
  const double upper = model_.jointLimits(1).upper;
  double q_prev = sim.output().status.q(1);
  for (int k = 0; k < 2000; ++k) {
    const SimOutput& out = sim.step(positionInput(sim, q_cmd));
    EXPECT_EQ(out.command, CommandOutcome::kClamped);
    EXPECT_LE(out.status.q_cmd(1), upper);
    EXPECT_LE(out.status.q(1) - q_prev, v_max * 1e-3 + 1e-9);
    q_prev = out.status.q(1);
  }
  EXPECT_NEAR(sim.output().status.q(1), upper, 1e-6);
  EXPECT_DOUBLE_EQ(sim.output().status.q_cmd(1), upper);
  EXPECT_EQ(sim.output().counters.clamped - clamped0, 2000);
  EXPECT_GT(sim.output().counters.step_limited, 0);
  // A jump within the position limits is only step limited.
  const int64_t clamped1 = sim.output().counters.clamped;
  const int64_t limited1 = sim.output().counters.step_limited;
  q_cmd(1) = 0.0;
  EXPECT_EQ(sim.step(positionInput(sim, q_cmd)).command, CommandOutcome::kClamped);
  EXPECT_EQ(sim.output().counters.clamped, clamped1);
  EXPECT_EQ(sim.output().counters.step_limited, limited1 + 1);
  EXPECT_NEAR(sim.output().status.q_cmd(1), upper - v_max * 1e-3, 1e-12);
  // Joint velocity never exceeded the limit.
  EXPECT_LE(std::abs(sim.output().qd_true(1)), v_max + 1e-9);
}

TEST_F(SimSafety, TorqueCommandsAreClampedToTheEffortLimits) {
  SimParams p;
  p.mode = ControlMode::kTorque;
  Simulator sim(model_, lwrHome(), p);
  while (sim.utime() < 250000) sim.step(torqueInput(sim, JointVector::Zero(7)));
  JointVector tau = JointVector::Zero(7);
  tau(6) = 500.0;
  const SimOutput& out = sim.step(torqueInput(sim, tau));
  EXPECT_EQ(out.command, CommandOutcome::kClamped);
  // The measured torque also carries ODE's tiny constraint-row residual about the axis.
  EXPECT_LE(std::abs(out.status.tau(6)), model_.jointLimits(6).effort + 1e-3);
  EXPECT_LT(out.status.tau_cmd(6), 500.0);
  EXPECT_EQ(out.counters.clamped, 1);
}

TEST_F(SimSafety, StaleAndFutureCommandsAreCountedAndIgnored) {
  Simulator sim(model_, lwrHome());
  passGuard(sim);
  JointVector away = sim.output().status.q;
  away(2) += 0.01;
  SimInput old = positionInput(sim, away);
  old.command.utime = sim.utime() - 11000;  // older than the 10 ms stale timeout
  EXPECT_EQ(sim.step(old).command, CommandOutcome::kStale);
  SimInput future = positionInput(sim, away);
  future.command.utime = sim.utime() + 1000;
  EXPECT_EQ(sim.step(future).command, CommandOutcome::kStale);
  SimInput counted_by_caller;
  counted_by_caller.stale = 3;
  sim.step(counted_by_caller);
  EXPECT_EQ(sim.output().counters.stale, 5);
  // A command a few cycles old (within the timeout) is still good.
  SimInput recent = positionInput(sim, away);
  recent.command.utime = sim.utime() - 5000;
  EXPECT_NE(sim.step(recent).command, CommandOutcome::kStale);
}

TEST_F(SimSafety, HoldsWhenCommandsStopAndComesToRest) {
  for (ControlMode mode : {ControlMode::kPosition, ControlMode::kTorque}) {
    SimParams p;
    p.mode = mode;
    Simulator sim(model_, lwrHome(), p);
    // Move: position ramp on A1 (position mode) or a torque on A1 (torque mode).
    for (int k = 0; sim.utime() < 600000; ++k) {
      if (mode == ControlMode::kPosition) {
        JointVector q = lwrHome();
        q(0) += 0.5 * static_cast<double>(sim.utime()) * 1e-6;
        sim.step(positionInput(sim, q));
      } else {
        JointVector tau = JointVector::Zero(7);
        tau(0) = 2.0;
        sim.step(torqueInput(sim, tau));
      }
    }
    ASSERT_FALSE(sim.output().holding) << toString(mode);
    ASSERT_GT(std::abs(sim.output().qd_true(0)), 0.05) << toString(mode);
    EXPECT_EQ(sim.output().counters.hold_events, 0);
    // Commands stop: the last command stays in force for the stale timeout, then the arm holds.
    for (int k = 1; k <= 10; ++k) EXPECT_FALSE(sim.step(SimInput{}).holding) << k;
    const SimOutput& out = sim.step(SimInput{});
    EXPECT_TRUE(out.holding);
    EXPECT_EQ(out.counters.hold_events, 1);
    for (int k = 0; k < 20; ++k) sim.step(SimInput{});
    EXPECT_LE(sim.output().qd_true.cwiseAbs().maxCoeff(), 1e-3) << toString(mode);
    EXPECT_LE(sim.output().status.qd.cwiseAbs().maxCoeff(), 1e-3) << toString(mode);
    const JointVector q_hold = sim.output().status.q;
    for (int k = 0; k < 500; ++k) sim.step(SimInput{});
    EXPECT_LT((sim.output().status.q - q_hold).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_EQ(sim.output().counters.hold_events, 1);
  }
}

TEST_F(SimSafety, BadCommandsAreRejectedCountedAndTheArmHolds) {
  Simulator sim(model_, lwrHome());
  passGuard(sim);
  const JointVector q_before = sim.output().status.q;
  const int64_t rejected0 = sim.output().counters.rejected;

  SimInput nan_cmd = positionInput(sim, q_before);
  nan_cmd.command.q(3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(sim.step(nan_cmd).command, CommandOutcome::kRejected);

  SimInput inf_cmd = positionInput(sim, q_before);
  inf_cmd.command.q(0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(sim.step(inf_cmd).command, CommandOutcome::kRejected);

  SimInput short_cmd = positionInput(sim, q_before);
  short_cmd.command.q.resize(6);
  EXPECT_EQ(sim.step(short_cmd).command, CommandOutcome::kRejected);

  // A torque-only command in position mode does not fit the mode.
  EXPECT_EQ(sim.step(torqueInput(sim, JointVector::Zero(7))).command, CommandOutcome::kRejected);

  SimInput undecodable;
  undecodable.rejected = 2;  // the node's count of messages it could not decode
  sim.step(undecodable);

  EXPECT_EQ(sim.output().counters.rejected - rejected0, 6);
  for (int k = 0; k < 20; ++k) {
    SimInput bad = positionInput(sim, q_before);
    bad.command.q(1) = std::numeric_limits<double>::quiet_NaN();
    sim.step(bad);
  }
  EXPECT_TRUE(sim.output().holding);
  EXPECT_LT((sim.output().status.q - q_before).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_TRUE(sim.output().status.q.allFinite());
  EXPECT_TRUE(sim.output().healthy);
}

// Torque mode is the LWR's joint impedance: torque commands get zero stiffness, position-only
// commands the stiff servo (full stiffness), so one controller can alternate a position-level
// and a torque-level controller on the same arm.
TEST_F(SimSafety, TorqueModeServoesPositionOnlyCommands) {
  SimParams p;
  p.mode = ControlMode::kTorque;
  Simulator sim(model_, lwrHome(), p);
  while (sim.utime() < 250000) sim.step(torqueInput(sim, JointVector::Zero(7)));
  // A constant torque on joint 4 moves the arm (zero stiffness).
  JointVector tau = JointVector::Zero(7);
  tau(3) = 2.0;
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(sim.step(torqueInput(sim, tau)).command, CommandOutcome::kAccepted);
  }
  const JointVector q_moved = sim.output().status.q;
  EXPECT_GT(std::abs(q_moved(3) - lwrHome()(3)), 1e-3);
  EXPECT_DOUBLE_EQ(sim.output().status.tau_cmd(3), 2.0);
  // Position commands: the servo takes over where the arm is and tracks a small step.
  JointVector target = q_moved;
  target(0) += 0.001;
  for (int k = 0; k < 50; ++k) {
    ASSERT_EQ(sim.step(positionInput(sim, target)).command, CommandOutcome::kAccepted);
  }
  EXPECT_LT((sim.output().status.q - target).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(sim.output().status.tau_cmd.norm(), 0.0);
  // Back to torques: zero stiffness again (the arm yields to the torque).
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(sim.step(torqueInput(sim, tau)).command, CommandOutcome::kAccepted);
  }
  EXPECT_GT(std::abs(sim.output().status.q(3) - target(3)), 1e-3);
  // A command with a wrong-size torque vector is still rejected.
  SimInput bad = torqueInput(sim, tau);
  bad.command.tau.resize(6);
  EXPECT_EQ(sim.step(bad).command, CommandOutcome::kRejected);
}

TEST_F(SimSafety, RejectsBadParameters) {
  SimParams p;
  p.stale_timeout = 0.0;
  KITT_EXPECT_THROW_MSG(Simulator(model_, lwrHome(), p), "stale_timeout");
  p = SimParams{};
  p.observer_gain = 5000.0;
  KITT_EXPECT_THROW_MSG(Simulator(model_, lwrHome(), p), "observer_gain");
  p = SimParams{};
  p.dt = 1.5e-7;
  KITT_EXPECT_THROW_MSG(Simulator(model_, lwrHome(), p), "microseconds");
}

TEST_F(SimSafety, PushesWithBadFieldsAreRejected) {
  Simulator sim(model_, lwrHome());
  Push p;
  EXPECT_FALSE(sim.makePush("no_such_link", core::Vector3::Zero(), core::Vector3::UnitX(), 1.0, p));
  EXPECT_FALSE(sim.makePush("link_0", core::Vector3::Zero(), core::Vector3::UnitX(), 1.0, p));
  EXPECT_FALSE(sim.makePush("link_3", core::Vector3::Zero(), core::Vector3::UnitX(), 0.0, p));
  SimInput in;
  in.num_pushes = 1;
  in.pushes[0].body = 0;
  sim.step(in);
  EXPECT_EQ(sim.output().counters.pushes_rejected, 1);
  EXPECT_LT(sim.output().tau_ext_true.norm(), 1e-12);
}

}  // namespace
}  // namespace kitt::sim
