// The sensing block (sim/sensing.hpp): the errors of the published external torques (bias,
// noise, the model error of an unknown payload and mis-estimated links), the cycle's jitter, and
// the hand that grips along a link, trembles and decides late. Each measured against what it
// must be, from the seeded generator's own draws or from the model.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "kitt/core/check.hpp"
#include "kitt/core/dynamics.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/test/sim_test_util.hpp"

namespace kitt::sim {
namespace {

using core::JointVector;
using core::Vector3;
using testing::lwrHome;
using testing::lwrModel;
using testing::passGuard;
using testing::positionInput;

Scenario withSensing(const SensingParams& s) {
  Scenario sc;
  sc.source = "<test>";
  sc.sensing = s;
  return sc;
}

// Hold the start pose for @p seconds, collecting tau_ext of the last @p keep seconds.
std::vector<JointVector> holdAndRecord(Simulator& sim, double seconds, double keep) {
  std::vector<JointVector> out;
  const JointVector q = lwrHome();
  const int steps = static_cast<int>(seconds * 1000);
  for (int k = 0; k < steps; ++k) {
    const SimOutput& o = sim.step(positionInput(sim, q));
    if (k >= steps - static_cast<int>(keep * 1000)) out.push_back(o.status.tau_ext);
  }
  return out;
}

TEST(SimSensing, RealisticTorqueErrorsAreTheBiasTheNoiseAndTheModelError) {
  const core::KinematicModel model = lwrModel();
  const SensingParams s = realisticSensing();
  Simulator sim(model, lwrHome(), {}, withSensing(s));
  passGuard(sim);
  const std::vector<JointVector> taus = holdAndRecord(sim, 1.0, 0.5);
  const int n = model.numJoints();
  const double count = static_cast<double>(taus.size());
  JointVector mean = JointVector::Zero(n);
  for (const JointVector& t : taus) mean += t;
  mean /= count;
  JointVector var = JointVector::Zero(n);
  for (const JointVector& t : taus) var += (t - mean).cwiseAbs2();
  var /= count - 1.0;
  // At rest the observer sees g_model(q) - g_arm(q): the payload and inertia the URDF lacks.
  core::DynamicsData d_model(model);
  core::DynamicsData d_arm(sim.physicalArm());
  const JointVector q = sim.output().status.q;
  core::updateDynamics(model, d_model, q);
  core::updateDynamics(sim.physicalArm(), d_arm, q);
  JointVector g_model;
  JointVector g_arm;
  core::gravityTorques(model, d_model, core::kGravityW, g_model);
  core::gravityTorques(sim.physicalArm(), d_arm, core::kGravityW, g_arm);
  const JointVector model_error = g_model - g_arm;
  const JointVector& bias = sim.sensingNoise().bias();
  double largest_model_error = 0.0;
  for (int j = 0; j < n; ++j) {
    EXPECT_LE(std::abs(bias(j)), s.torque_bias);
    // The mean of 500 samples: 4 standard errors of the noise, plus the servo's own residual.
    EXPECT_NEAR(mean(j), bias(j) + model_error(j), 4.0 * s.torque_noise / std::sqrt(count) + 1e-3)
        << "joint " << j;
    EXPECT_NEAR(std::sqrt(var(j)), s.torque_noise, 0.15 * s.torque_noise) << "joint " << j;
    // Inside KUKA's reported +-1.5 Nm.
    EXPECT_LT(std::abs(bias(j)) + std::abs(model_error(j)) + 3.0 * s.torque_noise, 1.5);
    largest_model_error = std::max(largest_model_error, std::abs(model_error(j)));
    std::printf("joint %d: bias %+.3f Nm, model error %+.3f Nm, noise %.3f Nm\n", j, bias(j),
                model_error(j), std::sqrt(var(j)));
  }
  EXPECT_GT(bias.cwiseAbs().maxCoeff(), 0.5 * s.torque_bias);  // drawn, not zero
  EXPECT_GT(largest_model_error, 0.1);  // the 0.1 kg payload is felt at the shoulder
  RecordProperty("largest_model_error_Nm", std::to_string(largest_model_error));
}

TEST(SimSensing, IdealSensingHasNoneOfIt) {
  const core::KinematicModel model = lwrModel();
  Simulator sim(model, lwrHome(), {}, withSensing(idealSensing()));
  passGuard(sim);
  int64_t previous = sim.utime();
  for (const JointVector& t : holdAndRecord(sim, 0.5, 0.25)) EXPECT_LT(t.cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(sim.utime() - previous, 500000);
  for (int b = 1; b <= model.numJoints(); ++b) {
    EXPECT_EQ(sim.physicalArm().bodyInertial(b).mass, model.bodyInertial(b).mass);
  }
}

TEST(SimSensing, EachCycleLastsDtPlusItsJitter) {
  SensingParams s = idealSensing();
  s.preset = "custom";
  s.cycle_jitter = 50e-6;
  Simulator sim(lwrModel(), lwrHome(), {}, withSensing(s));
  int64_t shortest = 1 << 30;
  int64_t longest = 0;
  const int64_t start = sim.utime();
  const int steps = 4000;
  for (int k = 0; k < steps; ++k) {
    const int64_t before = sim.utime();
    sim.step(positionInput(sim, lwrHome()));
    shortest = std::min(shortest, sim.utime() - before);
    longest = std::max(longest, sim.utime() - before);
  }
  EXPECT_GE(shortest, 950);
  EXPECT_LE(longest, 1050);
  EXPECT_LT(shortest, 960);  // the bound is reached, both ways
  EXPECT_GT(longest, 1040);
  // Uniform: the mean stays within 4 standard errors (50 / sqrt(3) / sqrt(4000) us) of 1 ms.
  EXPECT_NEAR(static_cast<double>(sim.utime() - start) / steps, 1000.0, 4.0 * 28.9 / 63.2);
}

TEST(SimSensing, TheSeedMakesARunReproducible) {
  const core::KinematicModel model = lwrModel();
  SensingParams s = realisticSensing();
  Simulator a(model, lwrHome(), {}, withSensing(s));
  Simulator b(model, lwrHome(), {}, withSensing(s));
  s.seed = 2;
  Simulator c(model, lwrHome(), {}, withSensing(s));
  for (int k = 0; k < 300; ++k) {
    a.step(positionInput(a, lwrHome()));
    b.step(positionInput(b, lwrHome()));
    c.step(positionInput(c, lwrHome()));
    ASSERT_EQ(a.output().status.tau_ext, b.output().status.tau_ext) << "step " << k;
    ASSERT_EQ(a.utime(), b.utime());
  }
  EXPECT_NE(a.sensingNoise().bias(), c.sensingNoise().bias());
  EXPECT_NE(a.physicalArm().bodyInertial(3).mass, c.physicalArm().bodyInertial(3).mass);
}

// The hand holds link_4 half way along it instead of at its end; the force acts there.
TEST(SimSensing, TheHandGripsAlongTheLink) {
  const core::KinematicModel model = lwrModel();
  const std::string yaml = R"(
sensing: {hand: {grip_along: 0.5}}
interactions:
  - link: link_4
    point: [0, 0, 0.1915]
    start: {time: 0.3}
    pull: {target: [-0.3, 0.3, 0.6]}
    force: {initial: 10, max: 10}
)";
  Scenario sc = parseScenario(yaml, model);
  EXPECT_EQ(sc.sensing.preset, "custom");
  Simulator sim(model, lwrHome(), {}, sc);
  passGuard(sim);
  int active = 0;
  core::KinematicData data(model);
  core::Jacobian3 J;
  for (int k = 0; k < 300; ++k) {
    core::forwardKinematics(model, data, sim.output().status.q);  // the step's start
    const SimOutput& o = sim.step(positionInput(sim, lwrHome()));
    if (!o.human.active) continue;
    ++active;
    const Vector3 p_BP = 0.5 * model.bodyEndPoint(4);
    core::pointPositionJacobian(model, data, 4, p_BP, J);
    EXPECT_TRUE(o.tau_ext_true.isApprox(J.transpose() * o.human.force_W, 1e-9));
    const Vector3 end = core::pointPosition(data, 4, model.bodyEndPoint(4));
    const Vector3 joint = data.p_WJ[3];
    EXPECT_NEAR((o.human.point_W - end).norm(), 0.5 * (end - joint).norm(), 1e-9);
  }
  EXPECT_GT(active, 200);
}

// The reaction delay: decisions on the point as perceived, the grip's force on the point as is.
TEST(SimSensing, TheHandDecidesOnWhatItSawAndPullsOnWhatIs) {
  const core::KinematicModel model = lwrModel();
  const std::string yaml = R"(
interactions:
  - link: link_7
    start: {time: 0.0}
    pull: {target: [0.5, 0.0, 0.5]}
    stiffness: 500
    damping: 0
    end: {tolerance: 0.01}
)";
  Scenario sc = parseScenario(yaml, model);
  HumanModel human;
  human.reset(sc);
  armInteractions(sc, human, 0.0);
  InteractionState& st = human.states[0];
  const Vector3 target(0.5, 0.0, 0.5);
  const Vector3 seen_far(0.3, 0.0, 0.5);
  Vector3 t;
  // Start: the hand takes the point where it is now.
  Vector3 f = humanStep(sc, 0, st, 0.0, 1e-3, target + Vector3(0.0, 0.0, 0.004), Vector3::Zero(),
                        seen_far, Vector3::Zero(), t);
  ASSERT_EQ(st.phase, InteractionPhase::kActive);
  EXPECT_EQ(st.start_point_W, target + Vector3(0.0, 0.0, 0.004));
  // At the target but not seen there yet: still active; the spring acts on the true point.
  f = humanStep(sc, 0, st, 0.1, 1e-3, target + Vector3(0.0, 0.0, 0.004), Vector3::Zero(),
                seen_far, Vector3::Zero(), t);
  EXPECT_EQ(st.phase, InteractionPhase::kActive);
  EXPECT_TRUE(f.isApprox(Vector3(0.0, 0.0, -2.0), 1e-12));  // 500 N/m x 4 mm
  // Seen at the target: done.
  humanStep(sc, 0, st, 0.2, 1e-3, target, Vector3::Zero(), target, Vector3::Zero(), t);
  EXPECT_EQ(st.phase, InteractionPhase::kDone);
}

TEST(SimSensing, TheTremorHasItsAmplitudeAndFrequency) {
  SensingParams s = idealSensing();
  s.hand.tremor = 0.5;
  s.hand.tremor_hz = 9.0;
  const SensingNoise noise(s, 7);
  double peak = 0.0;
  int crossings = 0;
  double previous = noise.tremor(0.0).x();
  for (int k = 1; k <= 10000; ++k) {
    const Vector3 f = noise.tremor(k * 1e-3);
    peak = std::max(peak, f.cwiseAbs().maxCoeff());
    if ((f.x() > 0.0) != (previous > 0.0)) ++crossings;
    previous = f.x();
  }
  EXPECT_NEAR(peak, 0.5, 0.005);
  // 10 s at 9 Hz +-10 %: 162 .. 198 zero crossings.
  EXPECT_GE(crossings, 161);
  EXPECT_LE(crossings, 199);
}

TEST(SimSensing, BadBlocksNameTheFieldAndTheLimit) {
  const core::KinematicModel model = lwrModel();
  KITT_EXPECT_THROW_MSG(parseScenario("sensing: {torque_bias: -1}\n", model, "s.yaml"),
                        "s.yaml: sensing.torque_bias: expected >= 0");
  KITT_EXPECT_THROW_MSG(parseScenario("sensing: {bias: 1}\n", model, "s.yaml"),
                        "s.yaml: sensing.bias: unknown key");
  KITT_EXPECT_THROW_MSG(parseScenario("sensing: {preset: perfect}\n", model, "s.yaml"),
                        "'perfect': expected 'ideal' or 'realistic'");
  KITT_EXPECT_THROW_MSG(parseScenario("sensing: {hand: {delay: 1}}\n", model, "s.yaml"),
                        "sensing.hand.delay: unknown key");
  EXPECT_EQ(parseScenario("sensing: realistic\n", model).sensing.describe(),
            realisticSensing().describe());
  SensingParams s = realisticSensing();
  s.cycle_jitter = 6e-4;
  KITT_EXPECT_THROW_MSG(Simulator(model, lwrHome(), {}, withSensing(s)),
                        "<test>: sensing.cycle_jitter = 0.0006: expected in [0, dt/2) s");
  s = realisticSensing();
  s.hand.grip_along = 1.5;
  KITT_EXPECT_THROW_MSG(Simulator(model, lwrHome(), {}, withSensing(s)),
                        "sensing.hand.grip_along = 1.5");
  s = realisticSensing();
  s.payload_mass = 25.0;
  KITT_EXPECT_THROW_MSG(Simulator(model, lwrHome(), {}, withSensing(s)),
                        "sensing.payload.mass = 25: expected in [0, 20] kg");
}

}  // namespace
}  // namespace kitt::sim
