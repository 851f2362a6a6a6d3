// SimNode + a tiny commander in one process over memq:// (lockstep): a joint trajectory is
// followed; a killed commander makes the sim hold; start order does not matter; a scenario pull
// and a SIM_PUSH give the expected external torques; two runs give identical status streams.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "kitt/test/sim_test_util.hpp"
#include "commander.hpp"
#include "kitt/core/dynamics.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/sim/scenario.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim_gate_t.hpp"

namespace kitt::sim {
namespace {

using core::JointVector;
using testing::Commander;
using testing::lwrHome;
using testing::lwrModel;

std::vector<double> homeVector() {
  const JointVector h = lwrHome();
  return {h.data(), h.data() + h.size()};
}

// Smooth motion of every joint starting at 0.3 s (after the 250 ms start-up guard).
std::vector<double> trajectory(double t, const kitt::lwr_status_t& /*status*/) {
  std::vector<double> q = homeVector();
  if (t < 0.3) return q;
  for (size_t j = 0; j < q.size(); ++j) {
    q[j] += 0.2 * (1.0 - 0.1 * static_cast<double>(j)) * (1.0 - std::cos(2.0 * M_PI * 0.5 * (t - 0.3)));
  }
  return q;
}

// One in-process session: the LCM instance, the simulator and its node.
struct Session {
  explicit Session(const SimNodeConfig& cfg, const Scenario& scenario = {},
                   const SimParams& params = {})
      : lcm("memq://"), sim(model, lwrHome(), params, scenario), node(lcm, sim, cfg) {}

  // Spin until the simulated time reaches t_us (or the wall-clock budget runs out).
  void runUntil(int64_t t_us, int max_spins = 200000) {
    for (int i = 0; i < max_spins && sim.utime() < t_us; ++i) node.spinOnce(50);
  }

  // Deliver what is queued (e.g. the last status to the commander) without stepping.
  void deliver() {
    while (lcm.handleTimeout(0) > 0) {
    }
  }

  core::KinematicModel model = lwrModel();
  lcm::LCM lcm;
  Simulator sim;
  SimNode node;
};

SimNodeConfig lockstep(double timeout = 0.5) {
  SimNodeConfig c;
  c.lockstep = true;
  c.lockstep_timeout = timeout;
  c.log_rejections = false;
  return c;
}

TEST(SimNodeLockstep, FollowsACommandedTrajectory) {
  Session s(lockstep());
  Commander cmd(s.lcm, &trajectory);
  s.runUntil(1500000);
  ASSERT_EQ(s.sim.utime(), 1500000);
  EXPECT_EQ(s.node.stats().misses, 0);
  EXPECT_EQ(s.node.stats().steps, 1500);
  // One status per millisecond of simulated time, utime strictly + 1000 µs.
  ASSERT_GE(cmd.statuses.size(), 1500U);
  int64_t last = -1;
  double worst = 0.0;
  for (size_t i = 0; i < cmd.statuses.size(); ++i) {
    const kitt::lwr_status_t& st = cmd.statuses[i];
    ASSERT_EQ(st.num_joints, 7);
    ASSERT_EQ(st.joint_torque_external.size(), 7U);
    if (st.utime == last) continue;  // re-published first status
    if (last >= 0) {
      EXPECT_EQ(st.utime, last + 1000);
      // The status at t reflects the command answering t - 1 ms.
      const std::vector<double>& q_cmd = cmd.commanded[i - 1];
      if (st.utime > 300000) {
        for (int j = 0; j < 7; ++j) {
          worst = std::max(worst, std::abs(st.joint_position_measured[static_cast<size_t>(j)] -
                                           q_cmd[static_cast<size_t>(j)]));
          EXPECT_DOUBLE_EQ(st.joint_position_commanded[static_cast<size_t>(j)],
                           q_cmd[static_cast<size_t>(j)]);
        }
      }
    }
    last = st.utime;
  }
  EXPECT_LE(worst, 1e-4);
  const SafetyCounters& c = s.sim.output().counters;
  EXPECT_EQ(c.guarded, 250);
  EXPECT_EQ(c.rejected, 0);
  EXPECT_EQ(c.stale, 0);
  EXPECT_GE(c.accepted, 1249);
  EXPECT_FALSE(s.sim.output().holding);
}

TEST(SimNodeLockstep, HoldsWithinTheTimeoutWhenTheCommanderDies) {
  Session s(lockstep(0.01));
  Commander cmd(s.lcm, &trajectory);
  s.runUntil(700000);  // moving at about 0.6 rad/s on A1
  ASSERT_GT(std::abs(s.sim.output().qd_true(0)), 0.1);
  cmd.kill();
  const int64_t misses0 = s.node.stats().misses;
  s.runUntil(750000);  // 50 lockstep timeouts of 10 ms
  EXPECT_EQ(s.node.stats().misses - misses0, 50);
  const SimOutput& out = s.sim.output();
  EXPECT_TRUE(out.holding);
  EXPECT_EQ(out.counters.hold_events, 1);
  EXPECT_EQ(out.counters.misses, 50);
  EXPECT_LE(out.status.qd.cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LE(out.qd_true.cwiseAbs().maxCoeff(), 1e-3);
}

TEST(SimNodeLockstep, WaitsForALateCommanderWithoutAdvancingTime) {
  Session s(lockstep());
  Commander cmd(s.lcm, &trajectory);
  cmd.ignoreFirst(4);
  s.runUntil(10000);
  EXPECT_GE(s.node.stats().republished, 4);
  // Every status before the first answer had utime 0.
  for (int i = 0; i < 4; ++i) EXPECT_EQ(cmd.statuses[static_cast<size_t>(i)].utime, 0);
  EXPECT_EQ(s.sim.utime(), 10000);
  EXPECT_EQ(s.node.stats().misses, 0);
}

// Gated lockstep: the sim steps only up to the largest SIM_GATE step_until, and a closed gate
// or a dead commander is waited for without a miss (the wall-clock timeout is 10 ms here).
TEST(SimNodeGate, StepsOnlyAsFarAsTheGateAllowsAndNeverCountsAMiss) {
  SimNodeConfig cfg = lockstep(0.01);
  cfg.gate = true;
  Session s(cfg);
  Commander cmd(s.lcm, &trajectory);
  for (int i = 0; i < 40; ++i) s.node.spinOnce(1);  // > 10 ms of wall time, gate closed
  EXPECT_EQ(s.sim.utime(), 0);
  kitt::sim_gate_t g{};
  g.step_until = 5000;
  s.lcm.publish(channels::kSimGate, &g);
  for (int i = 0; i < 40; ++i) s.node.spinOnce(1);
  EXPECT_EQ(s.sim.utime(), 5000) << "the sim stops at the first time >= step_until";
  g.step_until = 3000;  // an older gate never closes it again
  s.lcm.publish(channels::kSimGate, &g);
  g.step_until = 400000;
  s.lcm.publish(channels::kSimGate, &g);
  s.runUntil(400000);
  EXPECT_EQ(s.sim.utime(), 400000);
  cmd.kill();
  g.step_until = 500000;
  s.lcm.publish(channels::kSimGate, &g);
  for (int i = 0; i < 40; ++i) s.node.spinOnce(1);  // > 10 ms: no answer, no miss
  EXPECT_EQ(s.sim.utime(), 400000);
  EXPECT_EQ(s.node.stats().misses, 0);
  EXPECT_EQ(s.node.stats().gates_received, 4);
}

TEST(SimNodeGate, NeedsLockstep) {
  SimNodeConfig cfg;
  cfg.gate = true;
  lcm::LCM lcm("memq://");
  const core::KinematicModel model = lwrModel();
  Simulator sim(model, lwrHome());
  EXPECT_THROW(SimNode(lcm, sim, cfg), core::ConfigError);
}

TEST(SimNodeLockstep, BadCommandsAreRejectedAndCountedOnFriState) {
  Session s(lockstep());
  struct FriSpy {
    void on(const lcm::ReceiveBuffer* rbuf, const std::string&) {
      last.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size));
      ++count;
    }
    kitt::lwr_fri_state_t last;
    int count = 0;
  } spy;
  s.lcm.subscribe(channels::kLwrFriState, &FriSpy::on, &spy);
  // Answers with 6 joints for the first 400 statuses, then with NaN, then correctly.
  Commander cmd(s.lcm, [](double t, const kitt::lwr_status_t&) {
    std::vector<double> q = homeVector();
    if (t < 0.4) q.pop_back();
    else if (t < 0.5) q[2] = std::nan("");
    return q;
  });
  s.runUntil(600000);
  EXPECT_EQ(s.node.stats().misses, 0);  // a bad answer still answers the status
  const SafetyCounters& c = s.sim.output().counters;
  EXPECT_EQ(c.rejected, 500);
  EXPECT_EQ(c.accepted, 100);
  EXPECT_GE(spy.count, 60);  // 100 Hz
  EXPECT_EQ(spy.last.commands_rejected, 500);
  EXPECT_EQ(spy.last.fri_state, kitt::lwr_fri_state_t::FRI_STATE_CMD);
  EXPECT_EQ(spy.last.quality, kitt::lwr_fri_state_t::QUALITY_PERFECT);
  EXPECT_EQ(spy.last.control_mode, kitt::lwr_fri_state_t::CONTROL_POSITION);
  EXPECT_NEAR(spy.last.tcp_position[0], s.sim.output().X_WT.translation().x(), 1e-3);
}

TEST(SimNodeLockstep, ScenarioPullGivesTheExpectedExternalTorques) {
  const core::KinematicModel model = lwrModel();
  // The human pulls the elbow sideways with a fixed 10 N limit (no escalation): the stiff
  // position servo does not yield, so the force is constant.
  const Scenario scenario = parseScenario(R"(
interactions:
  - name: pull_elbow
    link: link_4
    point: [0, 0, 0.05]
    start: {time: 0.4}
    pull: {target: [0.0, 1.0, 0.6]}
    force: {initial: 10, max: 10, rate: 0}
    end: {duration: 2.0}
)", model, "inline");
  Session s(lockstep(), scenario);
  Commander cmd(s.lcm, [](double, const kitt::lwr_status_t&) { return homeVector(); });
  s.runUntil(400000);
  EXPECT_LT(cmd.statuses.back().joint_torque_external[1], 0.05);
  s.runUntil(900000);
  s.deliver();
  const SimOutput& out = s.sim.output();
  ASSERT_TRUE(out.human.active);
  EXPECT_NEAR(out.human.force_W.norm(), 10.0, 1e-9);
  // Expected: J_c^T f from the model at the measured pose, independent of the sim's ground truth.
  core::KinematicData kin(model);
  core::forwardKinematics(model, kin, out.status.q);
  core::Jacobian3 Jv;
  const Interaction& it = scenario.interactions[0];
  core::pointPositionJacobian(model, kin, it.body, it.p_BP, Jv);
  const JointVector expected = Jv.transpose() * out.human.force_W;
  const kitt::lwr_status_t& st = cmd.statuses.back();
  ASSERT_EQ(st.utime, out.status.utime);
  for (int j = 0; j < 7; ++j) {
    EXPECT_NEAR(st.joint_torque_external[static_cast<size_t>(j)], expected(j), 0.05) << j;
  }
  EXPECT_GT(expected.cwiseAbs().maxCoeff(), 2.0);
}

TEST(SimNodeLockstep, SimPushGivesTheExpectedExternalTorques) {
  Session s(lockstep());
  Commander cmd(s.lcm, [](double, const kitt::lwr_status_t&) { return homeVector(); });
  kitt::sim_push_t push;
  push.utime = 0;
  push.link = "link_7";
  push.point[0] = 0.0;
  push.point[1] = 0.0;
  push.point[2] = 0.0;
  push.force[0] = 0.0;
  push.force[1] = 0.0;
  push.force[2] = -20.0;  // pressing the flange down
  push.duration = 0.5;
  cmd.pushAt(300000, push);
  s.runUntil(700000);
  const SimOutput& out = s.sim.output();
  EXPECT_GT(out.tau_ext_true.cwiseAbs().maxCoeff(), 5.0);
  EXPECT_LT((out.status.tau_ext - out.tau_ext_true).cwiseAbs().maxCoeff(), 0.05);
  // The estimated tip wrench is the push.
  EXPECT_NEAR(out.wrench_tip_W(2), -20.0, 0.2);
  s.runUntil(1000000);  // the push ended at 0.8 s
  EXPECT_LT(s.sim.output().tau_ext_true.norm(), 1e-12);
  EXPECT_LT(s.sim.output().status.tau_ext.cwiseAbs().maxCoeff(), 0.05);
}

// Found by fuzz/lcm_messages_fuzz: lcm-gen's decode() throws on a negative array count or a
// string length < 1, which escaped the command and push handlers (and LCM aborts on the next
// handle()).
TEST(SimNodeLockstep, CorruptCommandAndPushBytesAreCountedAndTheSimGoesOn) {
  Session s(lockstep());
  Commander cmd(s.lcm, [](double, const kitt::lwr_status_t&) { return homeVector(); });
  s.runUntil(100000);
  auto bytesOf = [](const auto& m) {
    std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
    m.encode(b.data(), 0, static_cast<int>(b.size()));
    return b;
  };
  auto putInt32 = [](std::vector<uint8_t>& b, size_t at, uint32_t v) {
    for (size_t i = 0; i < 4; ++i) b[at + i] = static_cast<uint8_t>(v >> (24 - 8 * i));
  };
  kitt::lwr_command_t c;
  c.utime = 0;
  c.num_joints = 7;
  c.joint_position = homeVector();
  c.num_torques = 0;
  std::vector<uint8_t> command = bytesOf(c);
  putInt32(command, 20 + 8 * 7, 0xffffffffu);  // num_torques = -1
  kitt::sim_push_t p{};
  p.link = "link_7";
  p.duration = 0.1;
  std::vector<uint8_t> push = bytesOf(p);
  putInt32(push, 16, 0);  // the link's string length (0: no terminating NUL)
  s.lcm.publish(channels::kLwrCommand, command.data(), static_cast<unsigned>(command.size()));
  s.lcm.publish(channels::kSimPush, push.data(), static_cast<unsigned>(push.size()));
  EXPECT_NO_THROW(s.runUntil(200000));
  EXPECT_EQ(s.sim.utime(), 200000);
  EXPECT_EQ(s.node.stats().undecodable, 1);
  EXPECT_EQ(s.node.stats().pushes_received, 1);
  EXPECT_EQ(s.sim.output().counters.pushes_rejected, 1);
  EXPECT_EQ(s.node.stats().misses, 0);
}

TEST(SimNodeLockstep, TwoRunsWithTheSameInputsGiveIdenticalStatusStreams) {
  auto run = [](std::vector<std::vector<uint8_t>>& stream) {
    Session s(lockstep());
    Commander cmd(s.lcm, &trajectory);
    kitt::sim_push_t push;
    push.utime = 0;
    push.link = "link_5";
    push.point[0] = 0.01;
    push.point[1] = 0.0;
    push.point[2] = 0.05;
    push.force[0] = 4.0;
    push.force[1] = -3.0;
    push.force[2] = 2.0;
    push.duration = 0.2;
    cmd.pushAt(450000, push);
    s.runUntil(800000);
    // Drop the re-published copies of the first status (their count depends on wall time).
    for (size_t i = 0; i < cmd.raw.size(); ++i) {
      if (i > 0 && cmd.statuses[i].utime == 0) continue;
      stream.push_back(cmd.raw[i]);
    }
  };
  std::vector<std::vector<uint8_t>> a;
  std::vector<std::vector<uint8_t>> b;
  run(a);
  run(b);
  ASSERT_EQ(a.size(), 800U);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << "status " << i;
}

TEST(SimNodeFree, UnpacedRunPublishesEveryCycleAndStopsAtTheDuration) {
  SimNodeConfig cfg;
  cfg.rate = 0.0;
  cfg.duration = 0.5;
  Session s(cfg);
  struct Counter {
    void on(const lcm::ReceiveBuffer*, const std::string& channel) {
      if (channel == channels::kLwrStatus) ++status;
      if (channel == channels::kLwrFriState) ++fri;
      if (channel == channels::kSimWorld) ++world;
    }
    int status = 0;
    int fri = 0;
    int world = 0;
  } counter;
  s.lcm.subscribe(".*", &Counter::on, &counter);
  for (int i = 0; i < 10000 && s.node.spinOnce(10); ++i) {
  }
  s.lcm.handleTimeout(0);
  while (s.lcm.handleTimeout(0) > 0) {
  }
  EXPECT_TRUE(s.node.finished());
  EXPECT_EQ(s.sim.utime(), 500000);
  EXPECT_EQ(counter.status, 501);
  EXPECT_EQ(counter.fri, 51);
  EXPECT_EQ(counter.world, 6);
  // Without a controller the arm holds its start pose.
  EXPECT_LT((s.sim.output().status.q - lwrHome()).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace kitt::sim
