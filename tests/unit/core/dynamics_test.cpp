// Rigid-body dynamics of core/dynamics.hpp: RNEA gravity torques against a published regression
// value, the mass matrix against RNEA, C^T qd against finite differences of the kinetic energy,
// the momentum observer's first-order response, and no allocation in any of them.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>

#include "kitt/core/dynamics.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/test/allocation_counter.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::core {
namespace {

KinematicModel lwr() { return KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7"); }
KinematicModel testArm() {
  return KinematicModel::fromUrdfFile(test::sourcePath("robots/test_arm7.urdf"), "base", "tool");
}

JointVector randomQ(const KinematicModel& m, std::mt19937& rng) {
  JointVector q(m.numJoints());
  for (int j = 0; j < m.numJoints(); ++j) {
    std::uniform_real_distribution<double> u(0.8 * m.jointLimits(j).lower,
                                             0.8 * m.jointLimits(j).upper);
    q(j) = u(rng);
  }
  return q;
}

JointVector randomVector(int n, double scale, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-scale, scale);
  JointVector v(n);
  for (int j = 0; j < n; ++j) v(j) = u(rng);
  return v;
}

double kineticEnergy(const KinematicModel& m, DynamicsData& d, const JointVector& q,
                     const JointVector& qd) {
  updateDynamics(m, d, q);
  JointMatrix M;
  massMatrix(m, d, M);
  return 0.5 * qd.dot(M * qd);
}

TEST(Dynamics, LwrGravityTorquesMatchRegressionValue) {
  // Reference value from the ISIR CAD inertias, g = 9.81 (independent RNEA and ODE agree).
  const KinematicModel m = lwr();
  DynamicsData d(m);
  JointVector q(7);
  q << 0.3, 0.7, -0.2, -1.2, 0.4, 0.8, 0.1;
  updateDynamics(m, d, q);
  JointVector g;
  gravityTorques(m, d, kGravityW, g);
  const double expected[7] = {0.0, -30.734, -1.739, 11.423, -0.234, -0.0096, 0.0};
  for (int j = 0; j < 7; ++j) EXPECT_NEAR(g(j), expected[j], 1.5e-3) << "joint " << j;
}

TEST(Dynamics, MassMatrixColumnsAreInverseDynamicsOfUnitAccelerations) {
  std::mt19937 rng(7);
  for (const KinematicModel& m : {lwr(), testArm()}) {
    DynamicsData d(m);
    const int n = m.numJoints();
    for (int trial = 0; trial < 5; ++trial) {
      updateDynamics(m, d, randomQ(m, rng));
      JointMatrix M;
      massMatrix(m, d, M);
      EXPECT_LT((M - M.transpose()).norm(), 1e-12);
      EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Eigen::MatrixXd(M)).eigenvalues().minCoeff(), 0.0);
      const JointVector zero = JointVector::Zero(n);
      for (int i = 0; i < n; ++i) {
        JointVector e = JointVector::Zero(n);
        e(i) = 1.0;
        JointVector col;
        inverseDynamics(m, d, zero, e, Vector3::Zero(), col);
        EXPECT_LT((col - M.col(i)).norm(), 1e-10) << m.source() << " column " << i;
      }
    }
  }
}

TEST(Dynamics, CoriolisTransposeIsTheKineticEnergyGradient) {
  std::mt19937 rng(11);
  for (const KinematicModel& m : {lwr(), testArm()}) {
    DynamicsData d(m);
    DynamicsData fd(m);
    const int n = m.numJoints();
    for (int trial = 0; trial < 5; ++trial) {
      const JointVector q = randomQ(m, rng);
      const JointVector qd = randomVector(n, 1.5, rng);
      updateDynamics(m, d, q);
      JointVector ct;
      coriolisTransposeTorques(m, d, qd, ct);
      // (C^T qd)_i = d/dq_i (1/2 qd^T M(q) qd), central differences.
      constexpr double kH = 1e-6;
      for (int i = 0; i < n; ++i) {
        JointVector qp = q;
        JointVector qm = q;
        qp(i) += kH;
        qm(i) -= kH;
        const double grad = (kineticEnergy(m, fd, qp, qd) - kineticEnergy(m, fd, qm, qd)) / (2 * kH);
        EXPECT_NEAR(ct(i), grad, 1e-7) << m.source() << " joint " << i;
      }
      // Mdot = C + C^T: Mdot qd (directional difference) = C qd + C^T qd.
      JointMatrix Mp;
      JointMatrix Mm;
      updateDynamics(m, fd, q + kH * qd);
      massMatrix(m, fd, Mp);
      updateDynamics(m, fd, q - kH * qd);
      massMatrix(m, fd, Mm);
      const JointVector mdot_qd = (Mp - Mm) / (2 * kH) * qd;
      JointVector c;
      coriolisTorques(m, d, qd, c);
      EXPECT_LT((mdot_qd - c - ct).norm(), 1e-6) << m.source();
    }
  }
}

TEST(Dynamics, ObserverIsAFirstOrderLowPassOfTheExternalTorqueAtRest) {
  const KinematicModel m = lwr();
  DynamicsData d(m);
  JointVector q(7);
  q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  updateDynamics(m, d, q);
  JointVector g;
  gravityTorques(m, d, kGravityW, g);
  JointVector tau_ext(7);
  tau_ext << 1.0, -2.0, 0.5, 3.0, -0.2, 0.1, 0.05;
  // At rest the sensor carries gravity minus what the push takes over.
  const JointVector tau = g - tau_ext;
  MomentumObserverParams p;
  p.gain = 50.0;
  MomentumObserverState s;
  const JointVector zero = JointVector::Zero(7);
  const double dt = 1e-3;
  momentumObserverStep(m, d, p, s, q, zero, g, dt);
  for (int k = 1; k <= 200; ++k) {
    momentumObserverStep(m, d, p, s, q, zero, tau, dt);
    // Discrete first-order response: r_k = (1 - (1 - K dt)^k) tau_ext.
    const double expected = 1.0 - std::pow(1.0 - p.gain * dt, k);
    EXPECT_NEAR(s.residual(3), expected * tau_ext(3), 1e-9) << "sample " << k;
  }
  EXPECT_LT((s.residual - tau_ext).norm(), 1e-3);
}

TEST(Dynamics, NoAllocationAfterConstruction) {
  const KinematicModel m = lwr();
  DynamicsData d(m);
  std::mt19937 rng(3);
  const JointVector q = randomQ(m, rng);
  const JointVector qd = randomVector(7, 1.0, rng);
  MomentumObserverParams p;
  MomentumObserverState s;
  JointVector g;
  JointVector c;
  JointVector ct;
  JointMatrix M;
  test::AllocationCounter counter;
  updateDynamics(m, d, q);
  gravityTorques(m, d, kGravityW, g);
  coriolisTorques(m, d, qd, c);
  coriolisTransposeTorques(m, d, qd, ct);
  massMatrix(m, d, M);
  momentumObserverStep(m, d, p, s, q, qd, g, 1e-3);
  momentumObserverStep(m, d, p, s, q, qd, g, 1e-3);
  EXPECT_EQ(counter.allocations(), 0);
}

}  // namespace
}  // namespace kitt::core
