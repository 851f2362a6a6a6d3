// Kinematics against central finite differences of forward kinematics, and the no-allocation
// guarantee of the kinematics functions.

#include <gtest/gtest.h>

#include <random>

#include "kitt/core/kinematics.hpp"
#include "kitt/test/allocation_counter.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::core {
namespace {

class KinematicsTest : public ::testing::Test {
 protected:
  KinematicModel model_ =
      KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  std::mt19937 rng_{20150526};

  Eigen::VectorXd randomConfiguration() {
    Eigen::VectorXd q(model_.numJoints());
    for (int j = 0; j < model_.numJoints(); ++j) {
      const JointLimits& l = model_.jointLimits(j);
      q(j) = std::uniform_real_distribution<double>(l.lower, l.upper)(rng_);
    }
    return q;
  }
  Vector3 randomPoint() {
    std::uniform_real_distribution<double> u(-0.2, 0.2);
    return Vector3(u(rng_), u(rng_), u(rng_));
  }
};

}  // namespace

// Angular velocity that maps R_minus to R_plus over 2h: log(R_plus R_minus^T) / (2h).
Vector3 angularRate(const Matrix3& R_plus, const Matrix3& R_minus, double h) {
  const Eigen::AngleAxisd aa(R_plus * R_minus.transpose());
  return aa.axis() * aa.angle() / (2.0 * h);
}

namespace {

TEST_F(KinematicsTest, ModelHasTheLwrStructure) {
  EXPECT_EQ(model_.numJoints(), 7);
  EXPECT_EQ(model_.numBodies(), 8);
  EXPECT_EQ(model_.bodyName(0), "link_0");
  EXPECT_EQ(model_.bodyName(4), "link_4");
  EXPECT_EQ(model_.tipLinkName(), "link_7");
  EXPECT_EQ(model_.jointName(0), "joint_a1");
  EXPECT_NEAR(model_.jointLimits(1).upper, 2.0943951, 1e-7);
  EXPECT_NEAR(model_.jointLimits(5).effort, 38.0, 0.0);
}

TEST_F(KinematicsTest, ZeroConfigurationPointsStraightUp) {
  KinematicData data(model_);
  forwardKinematics(model_, data, Eigen::VectorXd::Zero(7));
  const Isometry3 X_WT = tipPose(model_, data);
  EXPECT_NEAR((X_WT.translation() - Vector3(0, 0, 1.1785)).norm(), 0.0, 1e-12);
  EXPECT_TRUE(X_WT.linear().isIdentity(1e-12));
}

TEST_F(KinematicsTest, JacobiansMatchFiniteDifferencesOnEveryBody) {
  KinematicData data(model_);
  KinematicData plus(model_);
  KinematicData minus(model_);
  Jacobian6 J;
  constexpr double kH = 1e-6;
  double worst = 0.0;
  for (int trial = 0; trial < 150; ++trial) {
    const Eigen::VectorXd q = randomConfiguration();
    forwardKinematics(model_, data, q);
    // Every body, with the tip and a random point each time.
    for (int body = 1; body < model_.numBodies(); ++body) {
      const Vector3 p_BP = (body == model_.numBodies() - 1 && trial % 2 == 0)
                               ? model_.link(model_.tipLink()).X_BL.translation()
                               : randomPoint();
      pointJacobian(model_, data, body, p_BP, J);
      ASSERT_EQ(J.cols(), 7);
      for (int j = 0; j < 7; ++j) {
        Eigen::VectorXd qp = q;
        Eigen::VectorXd qm = q;
        qp(j) += kH;
        qm(j) -= kH;
        forwardKinematics(model_, plus, qp);
        forwardKinematics(model_, minus, qm);
        const Vector3 v_fd =
            (pointPosition(plus, body, p_BP) - pointPosition(minus, body, p_BP)) / (2 * kH);
        const Vector3 w_fd =
            angularRate(plus.X_WB[static_cast<size_t>(body)].linear(),
                        minus.X_WB[static_cast<size_t>(body)].linear(), kH);
        const double err = std::max((J.block<3, 1>(0, j) - v_fd).norm(),
                                    (J.block<3, 1>(3, j) - w_fd).norm());
        worst = std::max(worst, err);
        ASSERT_LE(err, 1e-7) << "trial " << trial << " body " << body << " joint " << j;
      }
    }
  }
  RecordProperty("worst_jacobian_error", std::to_string(worst));
}

TEST_F(KinematicsTest, PositionJacobianIsTheTopOfTheGeometricOne) {
  KinematicData data(model_);
  Jacobian6 J;
  Jacobian3 Jv;
  for (int trial = 0; trial < 100; ++trial) {
    forwardKinematics(model_, data, randomConfiguration());
    const Vector3 p = randomPoint();
    for (int body = 0; body < model_.numBodies(); ++body) {
      pointJacobian(model_, data, body, p, J);
      pointPositionJacobian(model_, data, body, p, Jv);
      ASSERT_TRUE(Jv.isApprox(J.topRows<3>(), 1e-14) || (Jv.norm() == 0.0 && J.norm() == 0.0));
      // Joints at or after the body do not move it.
      for (int j = body; j < 7; ++j) ASSERT_EQ(J.col(j).norm(), 0.0);
    }
  }
}

TEST_F(KinematicsTest, LinkAndTipJacobiansAgree) {
  KinematicData data(model_);
  forwardKinematics(model_, data, randomConfiguration());
  Jacobian6 J_tip;
  Jacobian6 J_link;
  tipJacobian(model_, data, J_tip);
  linkPointJacobian(model_, data, model_.tipLink(), Vector3::Zero(), J_link);
  EXPECT_TRUE(J_tip.isApprox(J_link, 1e-15));
}

TEST_F(KinematicsTest, KinematicsFunctionsDoNotAllocate) {
  KinematicData data(model_);
  Jacobian6 J;
  Jacobian3 Jv;
  const Eigen::VectorXd q = randomConfiguration();
  JointVector q_fixed = q;
  test::AllocationCounter counter;
  forwardKinematics(model_, data, q);
  forwardKinematics(model_, data, q_fixed);
  const Isometry3 X = tipPose(model_, data);
  tipJacobian(model_, data, J);
  pointJacobian(model_, data, 4, model_.bodyEndPoint(4), J);
  pointPositionJacobian(model_, data, 3, Vector3(0.01, 0.0, 0.1), Jv);
  linkPointJacobian(model_, data, 2, Vector3::Zero(), J);
  const bool inside = withinPositionLimits(model_, q);
  EXPECT_EQ(counter.allocations(), 0);
  EXPECT_TRUE(inside);
  EXPECT_GT(X.translation().norm(), 0.0);
}

TEST_F(KinematicsTest, BodyEndPointsAreTheNextJointOrigins) {
  EXPECT_NEAR((model_.bodyEndPoint(0) - Vector3(0, 0, 0.102)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((model_.bodyEndPoint(3) - Vector3(0, 0, 0.2085)).norm(), 0.0, 1e-15);
  // Last body: the tip link is the body's own link, so its end point is the body origin; the
  // flange offset sits in joint a7's origin.
  EXPECT_NEAR(model_.bodyEndPoint(7).norm(), 0.0, 1e-15);
}

TEST_F(KinematicsTest, LumpedMassOfTheLwr) {
  double total = 0.0;
  for (int b = 0; b < model_.numBodies(); ++b) total += model_.bodyInertial(b).mass;
  EXPECT_NEAR(total, 1.21032 + 4 * 2.3034 + 1.6006 + 1.49302 + 0.10869, 1e-3);
  EXPECT_NEAR(model_.bodyInertial(4).com_B.y(), 0.032744, 1e-12);
}

}  // namespace
}  // namespace kitt::core

namespace kitt::core {
namespace {

// A chain with rotated origins, a skew axis, a negative coordinate axis and a continuous joint:
// exercises the general path of forwardKinematics as well as the coordinate-axis shortcut.
constexpr const char* kSkewChain = R"(<?xml version="1.0"?>
<robot name="skew">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 -0.2 0.5"/><axis xyz="0.3 0.4 0.866"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="a"/>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.1 0.3" rpy="0 0.4 0"/><axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="b"/>
  <joint name="j3" type="continuous"><parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0" rpy="1.0 0 0"/><axis xyz="1 0 0"/>
    <limit effort="1" velocity="1"/></joint>
  <link name="c"/>
  <joint name="flange" type="fixed"><parent link="c"/><child link="tool"/>
    <origin xyz="0 0 0.15" rpy="0 0 0.7"/></joint>
  <link name="tool"/>
</robot>)";

TEST(KinematicsGeneral, JacobianOfASkewChainMatchesFiniteDifferences) {
  const KinematicModel model = KinematicModel::fromUrdfString(kSkewChain, "base", "tool");
  ASSERT_EQ(model.axisKind(0), 3);
  ASSERT_EQ(model.axisKind(1), 2);
  ASSERT_EQ(model.axisSign(1), -1.0);
  ASSERT_FALSE(model.originIsTranslation(0));
  KinematicData data(model);
  KinematicData plus(model);
  KinematicData minus(model);
  Jacobian6 J;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  constexpr double kH = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    forwardKinematics(model, data, q);
    tipJacobian(model, data, J);
    const Isometry3 X = tipPose(model, data);
    ASSERT_TRUE(X.linear().isUnitary(1e-12));
    for (int j = 0; j < 3; ++j) {
      Eigen::Vector3d qp = q;
      Eigen::Vector3d qm = q;
      qp(j) += kH;
      qm(j) -= kH;
      forwardKinematics(model, plus, qp);
      forwardKinematics(model, minus, qm);
      const Isometry3 Xp = tipPose(model, plus);
      const Isometry3 Xm = tipPose(model, minus);
      const Vector3 v = (Xp.translation() - Xm.translation()) / (2 * kH);
      const Vector3 w = angularRate(Xp.linear(), Xm.linear(), kH);
      ASSERT_LE((J.block<3, 1>(0, j) - v).norm(), 1e-7) << "trial " << trial << " joint " << j;
      ASSERT_LE((J.block<3, 1>(3, j) - w).norm(), 1e-7) << "trial " << trial << " joint " << j;
    }
  }
}

}  // namespace
}  // namespace kitt::core
