// The measured comparison of the issue: the largest per-cycle joint-velocity change at a priority
// switch, TTC against a hard switch of stacks, on the same scenario (an execution during which a
// human pushes the end effector above fs, releases, then pushes the elbow between fi and fs).
// TTC's largest change during transitions must be at most 2x its largest change away from them.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "kitt/test/fake_plant.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_codec.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller {
namespace {

struct Smoothness {
  double at_switch = 0.0;    // largest |q_dot_k - q_dot_{k-1}| while a transition runs, rad/s
  double away = 0.0;         // largest elsewhere during the execution, rad/s
  int switches = 0;
};

// Force of the simulated human at time t (s from the start of the execution).
void human(double t, int& body, core::Vector3& f) {
  auto ramp = [t](double t0, double t1, double t2, double t3) {
    if (t < t0 || t > t3) return 0.0;
    if (t < t1) return (t - t0) / (t1 - t0);
    if (t <= t2) return 1.0;
    return (t3 - t) / (t3 - t2);
  };
  const double ee = ramp(1.0, 1.8, 3.0, 3.8);
  const double elbow = ramp(4.5, 5.2, 6.0, 6.7);
  if (ee > 0.0) {
    body = 7;
    f = 22.0 * ee * core::Vector3(0.0, -1.0, 0.0);
  } else if (elbow > 0.0) {
    body = 4;
    f = 11.0 * elbow * core::Vector3(0.0, 1.0, 0.0);
  } else {
    body = 0;
    f.setZero();
  }
}

Smoothness measure(const core::KinematicModel& model, bool hard_switch, double pole) {
  ControllerParams p = defaultParams(7);
  p.ttc.pole = pole;
  p.max_acceleration = 1e9;  // nothing may mask a jump
  Controller controller(model, p);
  controller.setHardSwitch(hard_switch);
  Eigen::VectorXd q0(7);
  q0 << 0.2, 0.8, 0.15, -1.5, 0.1, 0.75, 0.05;
  testing::FakePlant plant(model, q0);
  ControllerOutput out;
  controller.step(plant.status(), out);
  plant.apply(out.command);
  const core::Vector3 a = plant.flange();
  setPrimitive(controller, testing::linePrimitive(a, a + core::Vector3(0.08, 0.06, -0.04), 8.0));
  applyCommand(controller, testing::command(kitt::teach_command_t::EXECUTE, 1));
  Smoothness s;
  core::JointVector previous = out.qdot;
  int desired = kStackEe;
  bool in_transition = false;
  double t = 0.0;
  while (controller.mode() == Mode::kExecute) {
    int body = 0;
    core::Vector3 f;
    human(t, body, f);
    plant.push(body, f);
    controller.step(plant.status(), out);
    plant.apply(out.command);
    const double change = (out.qdot - previous).norm();
    previous = out.qdot;
    if (out.desired_stack != desired) {
      desired = out.desired_stack;
      in_transition = true;
      ++s.switches;
    }
    if (in_transition) {
      s.at_switch = std::max(s.at_switch, change);
      WeightVector target = WeightVector::Zero(kNumStacks);
      target(desired) = 1.0;
      if ((out.weights - target).cwiseAbs().maxCoeff() < 1e-3 || hard_switch) in_transition = false;
    } else if (t > 0.01) {
      s.away = std::max(s.away, change);
    }
    t += 1e-3;
  }
  return s;
}

TEST(TransitionSmoothness, TtcChangesAtSwitchesAreOfTheOrderOfThoseAwayFromThem) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  const double pole = defaultParams(7).ttc.pole;
  const Smoothness ttc = measure(model, false, pole);
  const Smoothness hard = measure(model, true, pole);
  std::printf("TTC (p = %.1f /s): largest per-cycle |dq_dot| at switches %.3e rad/s, away %.3e "
              "rad/s (ratio %.2f), %d switches\n",
              pole, ttc.at_switch, ttc.away, ttc.at_switch / ttc.away, ttc.switches);
  std::printf("hard switch: largest per-cycle |dq_dot| at switches %.3e rad/s, away %.3e rad/s "
              "(ratio %.1f), %d switches\n",
              hard.at_switch, hard.away, hard.at_switch / hard.away, hard.switches);
  RecordProperty("ttc_at_switch", std::to_string(ttc.at_switch));
  RecordProperty("ttc_away", std::to_string(ttc.away));
  RecordProperty("hard_at_switch", std::to_string(hard.at_switch));
  EXPECT_GE(ttc.switches, 4);
  EXPECT_EQ(ttc.switches, hard.switches);
  EXPECT_LE(ttc.at_switch, 2.0 * ttc.away);
  // The baseline jumps: at least 10x TTC's largest change at a switch.
  EXPECT_GT(hard.at_switch, 10.0 * ttc.at_switch);
  for (double p : {5.0, 10.0, 20.0, 40.0}) {
    const Smoothness s = measure(model, false, p);
    std::printf("  pole %5.1f: at switches %.3e, away %.3e, ratio %.2f\n", p, s.at_switch, s.away,
                s.at_switch / s.away);
  }
}

}  // namespace
}  // namespace kitt::controller
