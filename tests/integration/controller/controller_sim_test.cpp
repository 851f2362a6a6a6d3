// kitt-controller's node and kitt-sim's node in one process on one memq:// LCM, the sim in
// lockstep: a primitive is tracked; a push at the elbow below fs moves the elbow while the end
// effector keeps its primitive (the paper's claim); a push at the end effector above fs makes it
// follow the human; the executions with interaction publish refinement demonstrations.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "kitt/test/fake_plant.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::controller {
namespace {

core::JointVector home() {
  core::JointVector q(7);
  q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  return q;
}

struct Listener {
  void onTtc(const lcm::ReceiveBuffer*, const std::string&, const kitt::ttc_status_t* m) {
    ttc.push_back(*m);
  }
  void onDemo(const lcm::ReceiveBuffer*, const std::string&, const kitt::demonstration_t* m) {
    demos.push_back(*m);
  }
  std::vector<kitt::ttc_status_t> ttc;
  std::vector<kitt::demonstration_t> demos;
};

class ControllerSim : public ::testing::Test {
 protected:
  ControllerSim()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")),
        lcm_("memq://"),
        sim_(model_, home()),
        sim_node_(lcm_, sim_, lockstep()),
        controller_(model_, loadParams(test::sourcePath("robots/controller.yaml"), 7)),
        node_(lcm_, controller_) {
    lcm_.subscribe(channels::kTtcStatus, &Listener::onTtc, &listener_);
    lcm_.subscribe(channels::kDemonstration, &Listener::onDemo, &listener_);
  }

  static sim::SimNodeConfig lockstep() {
    sim::SimNodeConfig c;
    c.lockstep = true;
    c.lockstep_timeout = 1.0;
    c.log_rejections = false;
    return c;
  }

  // Until simulated time t (s) plus the tares so far: each EXECUTE holds the arm for
  // tare_time first, so the times of a test stay those of its primitive.
  void runUntil(double t) {
    const auto t_us = static_cast<int64_t>(std::llround((t + tare_offset_) * 1e6));
    for (int i = 0; i < 400000 && sim_.utime() < t_us; ++i) sim_node_.spinOnce(50);
    ASSERT_GE(sim_.utime(), t_us);
  }

  core::Vector3 flange() { return sim_.output().X_WT.translation(); }
  core::Vector3 point(int body) {
    core::KinematicData data(model_);
    core::forwardKinematics(model_, data, sim_.output().status.q);
    return core::pointPosition(data, body, model_.bodyEndPoint(body));
  }

  void publishPrimitive(const core::Vector3& delta, double duration) {
    const core::Vector3 a = flange();
    const kitt::primitive_t p = testing::linePrimitive(a, a + delta, duration);
    lcm_.publish(channels::kPrimitive, &p);
  }
  void execute(int sequence) {
    const kitt::teach_command_t c = testing::command(kitt::teach_command_t::EXECUTE, sequence);
    lcm_.publish(channels::kTeachCommand, &c);
    tare_offset_ += controller_.params().tare_time;
  }
  void push(const std::string& link, const core::Vector3& point, const core::Vector3& f,
            double duration) {
    kitt::sim_push_t m{};
    m.link = link;
    for (int i = 0; i < 3; ++i) {
      m.point[i] = point(i);
      m.force[i] = f(i);
    }
    m.duration = duration;
    lcm_.publish(channels::kSimPush, &m);
  }

  // Statuses of the running primitive between t0 and t1 (s since the primitive's start).
  std::vector<const kitt::ttc_status_t*> during(double t0, double t1) const {
    std::vector<const kitt::ttc_status_t*> r;
    for (const auto& m : listener_.ttc) {
      if (m.mode == kitt::ttc_status_t::MODE_EXECUTE && m.primitive == "ee" &&
          m.execution_time >= t0 && m.execution_time <= t1) {
        r.push_back(&m);
      }
    }
    return r;
  }

  core::KinematicModel model_;
  lcm::LCM lcm_;
  sim::Simulator sim_;
  sim::SimNode sim_node_;
  Controller controller_;
  ControllerNode node_;
  Listener listener_;
  double tare_offset_ = 0.0;
};

TEST_F(ControllerSim, TracksAPrimitiveWithinOneMillimetre) {
  runUntil(0.4);  // past the sim's 250 ms start-up guard
  publishPrimitive(core::Vector3(0.05, 0.12, -0.1), 4.0);
  execute(1);
  runUntil(4.6);
  const auto run = during(0.0, 4.0);
  ASSERT_GT(run.size(), 3900u);
  double worst = 0.0;
  for (const auto* m : run) worst = std::max(worst, m->ee_position_error);
  RecordProperty("ee_error_no_push_m", std::to_string(worst));
  std::printf("no push: largest EE error %.3f mm over %zu steps\n", worst * 1e3, run.size());
  EXPECT_LT(worst, 1e-3);
  EXPECT_EQ(listener_.ttc.back().last_command_sequence, 1);
  EXPECT_EQ(listener_.ttc.back().mode, kitt::ttc_status_t::MODE_IDLE);
  EXPECT_EQ(controller_.counters().rejected_inputs, 0);
  EXPECT_EQ(node_.stats().commands_published, node_.stats().statuses);
  EXPECT_EQ(sim_node_.stats().misses, 0);
  EXPECT_TRUE(listener_.demos.empty());
}

TEST_F(ControllerSim, ElbowPushBelowFsMovesTheElbowAndKeepsTheEndEffector) {
  runUntil(0.4);
  publishPrimitive(core::Vector3(0.0, 0.1, -0.05), 5.0);
  execute(1);
  runUntil(1.9);  // 1.5 s into the primitive (no approach: it starts where the flange is)
  const core::Vector3 elbow_before = point(4);
  push("link_4", model_.bodyEndPoint(4), core::Vector3(0.0, 10.0, 0.0), 1.5);
  runUntil(3.4);
  const core::Vector3 elbow_moved = point(4) - elbow_before;
  runUntil(5.8);
  const auto pushed = during(1.5, 3.0);
  ASSERT_GT(pushed.size(), 1400u);
  double worst = 0.0;
  int in_null_space = 0;
  for (const auto* m : pushed) {
    worst = std::max(worst, m->ee_position_error);
    if (m->desired_stack == kStackEeIc) ++in_null_space;
  }
  double worst_all = 0.0;
  for (const auto* m : during(0.0, 5.0)) worst_all = std::max(worst_all, m->ee_position_error);
  std::printf("elbow push 10 N: elbow moved %.1f mm, largest EE error %.3f mm while pushed, "
              "%.3f mm over the execution; [Tee,Tic] desired in %d of %zu steps\n",
              elbow_moved.norm() * 1e3, worst * 1e3, worst_all * 1e3, in_null_space,
              pushed.size());
  RecordProperty("ee_error_elbow_push_m", std::to_string(worst_all));
  EXPECT_GT(in_null_space, static_cast<int>(pushed.size()) * 8 / 10);
  EXPECT_GT(elbow_moved.norm(), 0.02);
  EXPECT_LE(worst_all, 3e-3);
  // The correction on link_4 teaches its null-space primitive.
  ASSERT_EQ(listener_.demos.size(), 1u);
  EXPECT_EQ(listener_.demos[0].primitive, "link_4");
  EXPECT_EQ(listener_.demos[0].kind, kitt::demonstration_t::KIND_REFINEMENT);
  EXPECT_NEAR(listener_.demos[0].correction_start, 1.5, 0.1);
}

TEST_F(ControllerSim, EndEffectorPushAboveFsMakesTheEndEffectorFollow) {
  runUntil(0.4);
  publishPrimitive(core::Vector3(0.0, 0.1, 0.0), 5.0);
  execute(1);
  runUntil(1.4);
  const core::Vector3 f(0.0, -25.0, 0.0);
  const core::Vector3 before = flange();
  const double reference_before = listener_.ttc.back().ee_position_desired[1];
  push("link_7", core::Vector3::Zero(), f, 1.5);
  runUntil(2.9);
  const core::Vector3 moved = flange() - before;
  const auto pushed = during(1.3, 2.5);
  int priority = 0;
  for (const auto* m : pushed) {
    if (m->desired_stack == kStackIcEe) ++priority;
  }
  std::printf("EE push 25 N: flange moved %.1f mm along the push while the primitive went the "
              "other way (the shifted reference moved %.1f mm in y), [Tic,Tee] desired in %d of "
              "%zu steps\n",
              moved.dot(f.normalized()) * 1e3,
              (listener_.ttc.back().ee_position_desired[1] - reference_before) * 1e3, priority,
              pushed.size());
  EXPECT_GT(priority, static_cast<int>(pushed.size()) / 2);
  EXPECT_GT(moved.dot(f.normalized()), 0.05);
  runUntil(5.8);
  ASSERT_GE(listener_.demos.size(), 1u);
  EXPECT_EQ(listener_.demos[0].primitive, "ee");
  EXPECT_EQ(listener_.demos[0].num_samples, 501);
}

}  // namespace
}  // namespace kitt::controller
