// The simulator's two physics engines side by side: ReducedArm (kitt's dynamics in joint
// coordinates, the default) against OdeArm (ODE's dWorldStep, the reference), on the measures of
// sim/README.md: static torques, the energy of a free swing and its trajectory against a fine
// step, position tracking under a load, rows at their bounds and at the stops.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "kitt/core/dynamics.hpp"
#include "kitt/sim/ode_arm.hpp"
#include "kitt/sim/reduced_arm.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/sim_test_util.hpp"

namespace kitt::sim {
namespace {

using core::JointVector;
using core::Vector3;
using testing::lwrHome;
using testing::lwrModel;
using testing::passGuard;
using testing::positionInput;
using testing::testArmHome;
using testing::testArmModel;

std::unique_ptr<ArmWorld> makeArm(Engine engine, const core::KinematicModel& model,
                                  const JointVector& q0) {
  if (engine == Engine::kOde) return std::make_unique<OdeArm>(model, q0);
  return std::make_unique<ReducedArm>(model, q0);
}

// Kinetic and potential energy of the arm, J.
double energy(const core::KinematicModel& model, const JointVector& q, const JointVector& qd,
              double* kinetic = nullptr) {
  core::DynamicsData d(model);
  core::updateDynamics(model, d, q);
  core::JointMatrix M;
  core::massMatrix(model, d, M);
  const double T = 0.5 * qd.dot(M * qd);
  double V = 0.0;
  for (int b = 1; b < model.numBodies(); ++b) {
    V -= model.bodyInertial(b).mass * core::kGravityW.dot(d.com_W[static_cast<size_t>(b)]);
  }
  if (kinetic != nullptr) *kinetic = T;
  return T + V;
}

// Largest |tau - g(q)| of the arm held at rest by hard motor rows, over random poses of both
// arms, Nm.
double staticTorqueError(Engine engine) {
  std::mt19937 rng(5);
  double worst = 0.0;
  for (const auto& [model, q0] : {std::pair{lwrModel(), lwrHome()},
                                  std::pair{testArmModel(), testArmHome()}}) {
    const int n = model.numJoints();
    for (int trial = 0; trial < 10; ++trial) {
      JointVector q(n);
      for (int j = 0; j < n; ++j) {
        std::uniform_real_distribution<double> u(0.7 * model.jointLimits(j).lower,
                                                 0.7 * model.jointLimits(j).upper);
        q(j) = u(rng);
      }
      auto arm = makeArm(engine, model, q);
      ArmActuation hold;
      hold.reset(n);
      for (int j = 0; j < n; ++j) hold.motor_max_torque(j) = model.jointLimits(j).effort;
      for (int k = 0; k < 20; ++k) arm->step(hold, 1e-3);
      JointVector tau;
      arm->feedbackTorques(tau);
      core::DynamicsData d(model);
      core::updateDynamics(model, d, arm->angles());
      JointVector g;
      core::gravityTorques(model, d, core::kGravityW, g);
      worst = std::max(worst, (tau - g).cwiseAbs().maxCoeff());
    }
  }
  return worst;
}

TEST(SimEngines, StaticTorquesEqualTheGravityVector) {
  const double reduced = staticTorqueError(Engine::kReduced);
  const double ode = staticTorqueError(Engine::kOde);
  std::printf("static torque error: reduced %.2e Nm, ode %.2e Nm\n", reduced, ode);
  // Measured 0 (reduced: the rows carry the same Newton-Euler pass as g(q), to rounding of
  // torques of ~100 Nm) and 5.2e-10 Nm (ODE: its hinge rows' CFM and iterative error).
  EXPECT_LE(reduced, 1e-13);
  EXPECT_LE(ode, 1e-9);
}

struct Swing {
  double energy_drift = 0.0;  // max |E - E0| over the run / the largest kinetic energy
  double peak_kinetic = 0.0;  // J
  JointVector q_end;          // rad
};

// The LWR released at rest near its upright (unstable) equilibrium, no motor, no torque: a free
// fall and swing under gravity for 0.3 s with step h, inside the joint limits (no stop acts, so
// the energy is conserved).
Swing freeSwing(Engine engine, double h) {
  const core::KinematicModel model = lwrModel();
  JointVector q0(7);
  q0 << 0.1, 0.15, -0.1, 0.2, 0.1, -0.1, 0.05;
  auto arm = makeArm(engine, model, q0);
  ArmActuation none;
  none.reset(7);
  const double e0 = energy(model, q0, JointVector::Zero(7));
  Swing s;
  double worst = 0.0;
  const int steps = static_cast<int>(std::lround(0.3 / h));
  JointVector qd;
  for (int k = 0; k < steps; ++k) {
    arm->step(none, h);
    arm->rates(qd);
    for (int j = 0; j < 7; ++j) {
      EXPECT_GT(arm->angles()(j), model.jointLimits(j).lower) << "joint " << j << " step " << k;
      EXPECT_LT(arm->angles()(j), model.jointLimits(j).upper) << "joint " << j << " step " << k;
    }
    double T = 0.0;
    const double e = energy(model, arm->angles(), qd, &T);
    worst = std::max(worst, std::abs(e - e0));
    s.peak_kinetic = std::max(s.peak_kinetic, T);
  }
  s.energy_drift = worst / s.peak_kinetic;
  s.q_end = arm->angles();
  return s;
}

TEST(SimEngines, FreeSwingKeepsItsEnergyAndFollowsAFineStep) {
  const Swing reduced = freeSwing(Engine::kReduced, 1e-3);
  const Swing ode = freeSwing(Engine::kOde, 1e-3);
  const Swing fine = freeSwing(Engine::kReduced, 1e-5);
  const double reduced_err = (reduced.q_end - fine.q_end).cwiseAbs().maxCoeff();
  const double ode_err = (ode.q_end - fine.q_end).cwiseAbs().maxCoeff();
  std::printf("free swing, 0.3 s at 1 ms: peak kinetic energy %.3f J; energy drift / peak: reduced "
              "%.2e, ode %.2e (fine step %.2e); |q - q_fine| at 0.3 s: reduced %.2e rad, ode %.2e "
              "rad\n",
              reduced.peak_kinetic, reduced.energy_drift, ode.energy_drift, fine.energy_drift,
              reduced_err, ode_err);
  // Measured: peak kinetic energy 9.2 J; drift 9.8e-4 (reduced), 2.2e-3 (ODE), 9.9e-6 with the
  // 100 times finer step (first order, as semi-implicit Euler); distance to the fine step after
  // 0.3 s: 5.0e-3 rad (reduced), 3.9e-3 rad (ODE).
  EXPECT_GT(reduced.peak_kinetic, 5.0);  // a real swing
  EXPECT_LE(reduced.energy_drift, 2e-3);
  EXPECT_LE(ode.energy_drift, 4.5e-3);
  EXPECT_LE(fine.energy_drift, 2e-5);
  EXPECT_LE(reduced_err, 1e-2);
  EXPECT_LE(ode_err, 8e-3);
}

// Largest |q - q_cmd| of a smooth motion under a 30 N load on the last body, rad.
double trackingError(Engine engine, const core::KinematicModel& model, const JointVector& q0) {
  SimParams p;
  p.engine = engine;
  Simulator sim(model, q0, p);
  passGuard(sim);
  const int n = model.numJoints();
  double worst = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    JointVector q_cmd = q0;
    for (int j = 0; j < n; ++j) {
      q_cmd(j) += 0.3 * (1.0 - 0.1 * j) * (1.0 - std::cos(2.0 * M_PI * 0.5 * t));
    }
    SimInput in = positionInput(sim, q_cmd);
    if (k == 0) {
      EXPECT_TRUE(sim.makePush(model.tipLinkName(), Vector3::Zero(), Vector3(0, 30, -30), 10.0,
                               in.pushes[0]));
      in.num_pushes = 1;
    }
    const SimOutput& out = sim.step(in);
    if (k > 0) worst = std::max(worst, (out.status.q - q_cmd).cwiseAbs().maxCoeff());
  }
  return worst;
}

TEST(SimEngines, PositionServoTracksUnderALoad) {
  for (const auto& [model, q0] : {std::pair{lwrModel(), lwrHome()},
                                  std::pair{testArmModel(), testArmHome()}}) {
    const double reduced = trackingError(Engine::kReduced, model, q0);
    const double ode = trackingError(Engine::kOde, model, q0);
    std::printf("%s: tracking error under 30 N: reduced %.2e rad, ode %.2e rad\n",
                model.source().c_str(), reduced, ode);
    // Measured 2e-22 rad (reduced: the hard rows meet the target rate exactly; bound at the
    // rounding of an angle of ~1 rad) and 1.3e-10 rad (ODE).
    EXPECT_LE(reduced, 1e-15);
    EXPECT_LE(ode, 3e-10);
  }
}

// The momentum observer's error with both engines: sim_physics_test.

// The reduced engine's rows at their bounds: a hold whose shoulder motor (joint 2) may give only
// 30 % of the torque gravity needs sags there at that bound while the other joints stay exactly
// held; a free joint driven into its stop by 20 Nm is stopped there, and the stop row carries
// the 20 Nm. ODE's result of the same sag is the comparison.
TEST(SimEngines, RowsAtTheirTorqueBoundsAndAtTheStops) {
  const core::KinematicModel model = lwrModel();
  const JointVector q0 = lwrHome();
  core::DynamicsData d(model);
  core::updateDynamics(model, d, q0);
  JointVector g;
  core::gravityTorques(model, d, core::kGravityW, g);
  ASSERT_GT(std::abs(g(1)), 10.0);
  ArmActuation weak;
  weak.reset(7);
  for (int j = 0; j < 7; ++j) weak.motor_max_torque(j) = model.jointLimits(j).effort;
  weak.motor_max_torque(1) = 0.3 * std::abs(g(1));
  JointVector sag[2];
  for (const Engine engine : {Engine::kReduced, Engine::kOde}) {
    auto arm = makeArm(engine, model, q0);
    for (int k = 0; k < 100; ++k) arm->step(weak, 1e-3);
    JointVector tau;
    arm->feedbackTorques(tau);
    sag[engine == Engine::kOde ? 1 : 0] = arm->angles() - q0;
    if (engine == Engine::kReduced) {
      EXPECT_NEAR(std::abs(tau(1)), weak.motor_max_torque(1), 1e-9);
      for (int j = 0; j < 7; ++j) {
        if (j != 1) {
          EXPECT_EQ(arm->angles()(j), q0(j)) << "joint " << j;
        }
      }
      const auto* reduced = dynamic_cast<const ReducedArm*>(arm.get());
      ASSERT_NE(reduced, nullptr);
      EXPECT_EQ(reduced->unsettledSteps(), 0);
      EXPECT_GT(reduced->lastIterations(), 1);  // the active-set path, not the fast one
    }
  }
  // Gravity pulls joint 2 by the same 0.1 s fall in both engines.
  EXPECT_GT(std::abs(sag[0](1)), 0.01);
  std::printf("sag of joint 2 at 30 %% torque after 0.1 s: reduced %.7f rad, ode %.7f rad "
              "(relative difference %.2e)\n",
              sag[0](1), sag[1](1), std::abs(sag[0](1) - sag[1](1)) / std::abs(sag[1](1)));
  // Measured 1.4e-6 relative.
  EXPECT_NEAR(sag[0](1), sag[1](1), 3e-6 * std::abs(sag[1](1)));

  // Joint 7 free (no motor row), 20 Nm added: it turns into its upper stop and stays there.
  ReducedArm arm(model, q0);
  ArmActuation push = weak;
  push.motor_max_torque(1) = model.jointLimits(1).effort;
  push.motor_max_torque(6) = 0.0;
  push.added_torque(6) = 20.0;
  for (int k = 0; k < 1500; ++k) arm.step(push, 1e-3);
  const double stop = model.jointLimits(6).upper + ArmWorldParams{}.stop_margin;
  JointVector tau;
  arm.feedbackTorques(tau);
  std::printf("joint 7 at its stop: %.3e rad past it, stop torque %.9f Nm\n",
              arm.angles()(6) - stop, tau(6));
  // Measured: at the stop to the last bit, carrying the 20 Nm (the bounds: rounding).
  EXPECT_NEAR(arm.angles()(6), stop, 1e-12);
  EXPECT_NEAR(tau(6), -20.0, 1e-9);
}

}  // namespace
}  // namespace kitt::sim
