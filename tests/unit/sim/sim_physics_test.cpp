// Physics of the simulated arm: body placement (static torques equal the model's gravity
// vector), the joint feedback torque formula, position tracking under load, the momentum
// observer, torque mode, determinism and the allocation-free step, on the LWR and on the second
// 7-joint test arm.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <vector>

#include "kitt/core/dynamics.hpp"
#include "kitt/sim/ode_arm.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/allocation_counter.hpp"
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
using testing::torqueInput;

JointVector gravityOf(const core::KinematicModel& m, const JointVector& q) {
  core::DynamicsData d(m);
  core::updateDynamics(m, d, q);
  JointVector g;
  core::gravityTorques(m, d, core::kGravityW, g);
  return g;
}

JointVector randomPose(const core::KinematicModel& m, std::mt19937& rng) {
  JointVector q(m.numJoints());
  for (int j = 0; j < m.numJoints(); ++j) {
    std::uniform_real_distribution<double> u(0.7 * m.jointLimits(j).lower,
                                             0.7 * m.jointLimits(j).upper);
    q(j) = u(rng);
  }
  return q;
}

TEST(SimPhysics, HingeAnglesReadTheStartPose) {
  for (const auto& [model, q0] : {std::pair{lwrModel(), lwrHome()},
                                  std::pair{testArmModel(), testArmHome()}}) {
    OdeArm arm(model, q0);
    EXPECT_LT((arm.angles() - q0).norm(), 1e-12) << model.source();
    // The bodies are where the kinematics put them: the tip's end point agrees.
    core::KinematicData kin(model);
    core::forwardKinematics(model, kin, q0);
    const int last = model.numJoints();
    const Vector3 p_end = model.bodyEndPoint(last);
    EXPECT_LT((arm.pointPosition(last, p_end) - kin.X_WB[static_cast<size_t>(last)] * p_end).norm(),
              1e-12);
  }
}

TEST(SimPhysics, StaticJointTorquesEqualTheModelGravityVector) {
  std::mt19937 rng(5);
  for (const core::KinematicModel& model : {lwrModel(), testArmModel()}) {
    for (int trial = 0; trial < 5; ++trial) {
      // The home pose (A1 and A3 carry no gravity there), then random poses.
      const JointVector q0 = trial == 0 ? (model.numJoints() == 7 && model.jointName(0) == "joint_a1"
                                               ? lwrHome()
                                               : testArmHome())
                                        : randomPose(model, rng);
      Simulator sim(model, q0);
      for (int k = 0; k < 50; ++k) sim.step(SimInput{});
      const core::RobotStatus& s = sim.output().status;
      EXPECT_LT((s.q - q0).cwiseAbs().maxCoeff(), 1e-9) << model.source();
      const JointVector g = gravityOf(model, s.q);
      for (int j = 0; j < model.numJoints(); ++j) {
        EXPECT_NEAR(s.tau(j), g(j), 1e-6) << model.source() << " trial " << trial << " joint " << j;
      }
    }
  }
}

TEST(SimPhysics, FeedbackTorqueNeedsTheComToAnchorShift) {
  // With a push f at point P of body 5, the servo's torques change by exactly -J_P^T f. The
  // formula tau = axis . (t1 + (c1 - anchor) x f1) must give that; axis . t1 alone does not.
  const core::KinematicModel model = lwrModel();
  const JointVector q0 = lwrHome();
  OdeArm arm(model, q0);
  ArmActuation hold;
  hold.reset(7);
  for (int j = 0; j < 7; ++j) hold.motor_max_torque(j) = model.jointLimits(j).effort;
  for (int k = 0; k < 20; ++k) arm.step(hold, 1e-3);
  JointVector tau0;
  arm.feedbackTorques(tau0);
  const JointVector g = gravityOf(model, arm.angles());
  EXPECT_LT((tau0 - g).cwiseAbs().maxCoeff(), 1e-6);

  const Vector3 p_BP(0.0, 0.05, 0.1);
  const Vector3 f(10.0, -5.0, 20.0);
  arm.addForce(5, p_BP, f);
  arm.step(hold, 1e-3);
  JointVector tau1;
  arm.feedbackTorques(tau1);
  core::KinematicData kin(model);
  core::forwardKinematics(model, kin, arm.angles());
  core::Jacobian3 Jv;
  core::pointPositionJacobian(model, kin, 5, p_BP, Jv);
  const JointVector expected = -(Jv.transpose() * f);
  EXPECT_LT(((tau1 - tau0) - expected).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT(expected.cwiseAbs().maxCoeff(), 1.0);
}

// Position tracking under a load: sim_engines_test, for both engines.

double observerError(const core::KinematicModel& model, const JointVector& q0, double amplitude,
                     double* true_norm, Engine engine = Engine::kReduced) {
  SimParams p;
  p.engine = engine;
  Simulator sim(model, q0, p);
  passGuard(sim);
  const int n = model.numJoints();
  double worst = 0.0;
  const double settle = 0.3;  // s: 30 observer time constants
  for (int k = 0; k < 1500; ++k) {
    const double t = static_cast<double>(k) * 1e-3;
    JointVector q_cmd = q0;
    for (int j = 0; j < n; ++j) {
      q_cmd(j) += amplitude * (1.0 - 0.1 * j) * (1.0 - std::cos(2.0 * M_PI * 0.25 * t));
    }
    SimInput in = positionInput(sim, q_cmd);
    if (k == 0) {
      // A constant 20 N push on a point of link 4 (the elbow's outer link).
      EXPECT_TRUE(sim.makePush(model.bodyName(4), Vector3(0.0, 0.05, 0.1),
                               Vector3(5.0, 15.0, -12.0), 10.0, in.pushes[0]));
      in.num_pushes = 1;
    }
    const SimOutput& out = sim.step(in);
    if (t >= settle) {
      worst = std::max(worst, (out.status.tau_ext - out.tau_ext_true).cwiseAbs().maxCoeff());
      *true_norm = out.tau_ext_true.cwiseAbs().maxCoeff();
    }
  }
  return worst;
}

TEST(SimPhysics, MomentumObserverRecoversAConstantPushAtRest) {
  for (const auto& [model, q0] : {std::pair{lwrModel(), lwrHome()},
                                  std::pair{testArmModel(), testArmHome()}}) {
    double true_norm = 0.0;
    const double err = observerError(model, q0, 0.0, &true_norm);
    EXPECT_LT(err, 0.05) << model.source();
    EXPECT_GT(true_norm, 1.0);
  }
}

TEST(SimPhysics, MomentumObserverRecoversAConstantPushWhileMovingSlowly) {
  for (const auto& [model, q0] : {std::pair{lwrModel(), lwrHome()},
                                  std::pair{testArmModel(), testArmHome()}}) {
    double true_norm = 0.0;
    const double err = observerError(model, q0, 0.1, &true_norm);
    EXPECT_LT(err, 0.05) << model.source();
    EXPECT_GT(true_norm, 1.0);
  }
}

// The same with ODE as the engine: the error is the observer's lag behind the changing dynamics,
// not the engine's (measured on the LWR: 3.65e-3 Nm reduced, 3.68e-3 Nm ODE).
TEST(SimPhysics, MomentumObserverErrorIsTheSameWithBothEngines) {
  double true_norm = 0.0;
  const double reduced = observerError(lwrModel(), lwrHome(), 0.1, &true_norm, Engine::kReduced);
  const double ode = observerError(lwrModel(), lwrHome(), 0.1, &true_norm, Engine::kOde);
  std::printf("observer error while moving under a 20 N push: reduced %.2e Nm, ode %.2e Nm\n",
              reduced, ode);
  EXPECT_LE(reduced, 7e-3);
  EXPECT_LE(ode, 7e-3);
  EXPECT_NEAR(reduced, ode, 0.02 * ode);  // measured 0.8 %
}

TEST(SimPhysics, ObserverShowsNoFalseTorqueWithoutContact) {
  const core::KinematicModel model = lwrModel();
  Simulator sim(model, lwrHome());
  passGuard(sim);
  double worst = 0.0;
  for (int k = 0; k < 1000; ++k) {
    JointVector q_cmd = lwrHome();
    for (int j = 0; j < 7; ++j) q_cmd(j) += 0.1 * (1.0 - std::cos(2.0 * M_PI * 0.25 * k * 1e-3));
    worst = std::max(worst, sim.step(positionInput(sim, q_cmd)).status.tau_ext.cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 0.05);
}

TEST(SimPhysics, TorqueModeCompensatesGravityAndYieldsToAPush) {
  const core::KinematicModel model = lwrModel();
  SimParams p;
  p.mode = ControlMode::kTorque;
  Simulator sim(model, lwrHome(), p);
  const JointVector zero = JointVector::Zero(7);
  while (sim.utime() < 250000) sim.step(torqueInput(sim, zero));
  const JointVector q_start = sim.output().status.q;
  for (int k = 0; k < 1000; ++k) sim.step(torqueInput(sim, zero));
  // Gravity compensation from the same model: the free arm does not sag.
  EXPECT_LT((sim.output().status.q - q_start).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_FALSE(sim.output().holding);
  EXPECT_LT((sim.output().status.tau - gravityOf(model, sim.output().status.q)).norm(), 1e-6);

  // A push moves the compliant arm, and a commanded torque is reported as commanded.
  SimInput in = torqueInput(sim, zero);
  ASSERT_TRUE(sim.makePush("link_7", Vector3::Zero(), Vector3(0, 10, 0), 0.2, in.pushes[0]));
  in.num_pushes = 1;
  sim.step(in);
  JointVector tau = zero;
  tau(0) = 0.5;
  for (int k = 0; k < 300; ++k) sim.step(torqueInput(sim, tau));
  EXPECT_GT((sim.output().status.q - q_start).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_DOUBLE_EQ(sim.output().status.tau_cmd(0), 0.5);
}

TEST(SimPhysics, TwoRunsWithTheSameInputsAreBitwiseIdentical) {
  const core::KinematicModel model = lwrModel();
  auto run = [&](std::vector<double>& trace) {
    Simulator sim(model, lwrHome());
    for (int k = 0; k < 800; ++k) {
      JointVector q_cmd = lwrHome();
      q_cmd(1) += 0.2 * std::sin(k * 1e-3 * 3.0);
      SimInput in = positionInput(sim, q_cmd);
      if (k == 400) {
        sim.makePush("link_5", Vector3(0, 0, 0.05), Vector3(3, -4, 5), 0.1, in.pushes[0]);
        in.num_pushes = 1;
      }
      const core::RobotStatus& s = sim.step(in).status;
      for (int j = 0; j < 7; ++j) {
        trace.push_back(s.q(j));
        trace.push_back(s.qd(j));
        trace.push_back(s.tau(j));
        trace.push_back(s.tau_ext(j));
      }
    }
  };
  std::vector<double> a;
  std::vector<double> b;
  run(a);
  run(b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

TEST(SimPhysics, StepDoesNotAllocate) {
  const core::KinematicModel model = lwrModel();
  for (ControlMode mode : {ControlMode::kPosition, ControlMode::kTorque}) {
    SimParams p;
    p.mode = mode;
    p.start_guard = 0.0;
    Simulator sim(model, lwrHome(), p);
    SimInput in = mode == ControlMode::kPosition ? positionInput(sim, lwrHome())
                                                 : torqueInput(sim, JointVector::Zero(7));
    ASSERT_TRUE(sim.makePush("link_4", Vector3::Zero(), Vector3(1, 2, 3), 1.0, in.pushes[0]));
    in.num_pushes = 1;
    for (int k = 0; k < 5; ++k) {
      in.command.utime = sim.utime();
      sim.step(in);
    }
    test::AllocationCounter counter;
    for (int k = 0; k < 100; ++k) {
      in.command.utime = sim.utime();
      sim.step(in);
    }
    EXPECT_EQ(counter.allocations(), 0) << toString(mode);
  }
}

TEST(SimPhysics, RejectsBodiesWithoutMass) {
  const std::string urdf = R"(<robot name="r">
    <link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
    <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
      <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
    <link name="b"/></robot>)";
  const core::KinematicModel m = core::KinematicModel::fromUrdfString(urdf, "a", "b", "massless");
  JointVector q0 = JointVector::Zero(1);
  KITT_EXPECT_THROW_MSG(OdeArm(m, q0), "positive mass");
  KITT_EXPECT_THROW_MSG(Simulator(lwrModel(), lwrHome().head(6)), "start pose has 6");
  JointVector far = lwrHome();
  far(1) = 3.0;
  KITT_EXPECT_THROW_MSG(Simulator(lwrModel(), far), "outside");
}

}  // namespace
}  // namespace kitt::sim
