// External force estimation: a known force f at the end of each link of the LWR, tau = J_C^T f,
// with and without noise; the detected contact link and the recovered force.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "kitt/controller/force_estimation.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/test/allocation_counter.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller {
namespace {

class ForceEstimation : public ::testing::Test {
 protected:
  ForceEstimation()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")),
        data_(model_),
        estimator_(model_) {
    params_.torque_threshold = defaultTorqueThresholds(7);
  }

  Eigen::VectorXd randomQ(std::mt19937& rng) {
    Eigen::VectorXd q(7);
    for (int j = 0; j < 7; ++j) {
      const auto& l = model_.jointLimits(j);
      q(j) = 0.9 * std::uniform_real_distribution<double>(l.lower, l.upper)(rng);
    }
    return q;
  }

  core::Vector3 randomForce(std::mt19937& rng, double min_norm, double max_norm) {
    std::normal_distribution<double> normal;
    core::Vector3 d(normal(rng), normal(rng), normal(rng));
    return d.normalized() * std::uniform_real_distribution<double>(min_norm, max_norm)(rng);
  }

  // tau = J_C^T f for f at the end of body b.
  Eigen::VectorXd torques(int body, const core::Vector3& f, core::Jacobian3& J) {
    core::pointPositionJacobian(model_, data_, body, model_.bodyEndPoint(body), J);
    return J.transpose() * f;
  }

  core::KinematicModel model_;
  core::KinematicData data_;
  ForceEstimator estimator_;
  ForceEstimationParams params_;
};

// The link each contact is reported on (see force_estimation.hpp): link_3 aliases to link_2
// (only a1, a2 loaded, same torques), the end of link_6 is the flange (link_7's origin).
int expectedBody(int body) {
  if (body == 3) return 2;
  if (body == 6) return 7;
  return body;
}

TEST_F(ForceEstimation, RecoversForceAndContactLinkWithoutNoise) {
  std::mt19937 rng(1);
  core::Jacobian3 J;
  for (int body = 2; body <= 7; ++body) {
    int cases = 0;
    int right_link = 0;
    double worst_force = 0.0;
    double worst_residual = 0.0;
    while (cases < 1000) {
      core::forwardKinematics(model_, data_, randomQ(rng));
      const core::Vector3 f = randomForce(rng, 5.0, 30.0);
      const Eigen::VectorXd tau = torques(body, f, J);
      // The contact must load its last joint above threshold for the rule to apply at all
      // (for links whose end lies on the last axis: the last loaded one).
      int last = -1;
      for (int j = 0; j < 7; ++j) {
        if (std::abs(tau(j)) > 2.0 * params_.torque_threshold(j)) last = j;
      }
      const int expected_last = (body == 3 || body == 5 || body == 7) ? body - 2 : body - 1;
      if (last != expected_last) continue;
      Eigen::JacobiSVD<Eigen::MatrixXd> svd{Eigen::MatrixXd(J)};
      const int rank = static_cast<int>((svd.singularValues().array() > 1e-9).count());
      if (svd.singularValues()(rank - 1) < 2.0 * params_.eps) continue;
      ++cases;
      ContactEstimate c;
      estimator_.estimate(model_, data_, tau, params_, c);
      ASSERT_TRUE(c.in_contact);
      if (c.body != expectedBody(body)) continue;
      ++right_link;
      // The reported point explains the torques, and a rank-3 contact Jacobian gives f back.
      if (rank == 3) {
        worst_residual = std::max(worst_residual, c.residual / tau.norm());
        worst_force = std::max(worst_force, (c.f_W - f).norm() / f.norm());
      }
    }
    // Link 5 (wrist centre) is told from link 4 (a5 origin, same axis) by the residual of 4
    // loaded joints only; link_3's torques are link_2's (expectedBody).
    const double rate = right_link / 1000.0;
    EXPECT_GE(rate, body == 5 ? 0.93 : 0.98) << "body " << body;
    EXPECT_LE(worst_residual, 1e-9) << "body " << body;
    EXPECT_LE(worst_force, 1e-9) << "body " << body;
    RecordProperty("link_rate_body_" + std::to_string(body), std::to_string(rate));
  }
}

TEST_F(ForceEstimation, ForceErrorWithNoiseIsBoundedByNoiseOverSigmaMin) {
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.02);  // Nm, 5 sigma below the a7 threshold
  core::Jacobian3 J;
  int cases = 0;
  int right_link = 0;
  double worst_ratio = 0.0;
  while (cases < 1000) {
    const int body = (cases % 2 == 0) ? 4 : 7;
    core::forwardKinematics(model_, data_, randomQ(rng));
    const core::Vector3 f = randomForce(rng, 5.0, 30.0);
    Eigen::VectorXd tau = torques(body, f, J);
    if (std::abs(tau(body == 4 ? 3 : 5)) < 2.0 * params_.torque_threshold(body == 4 ? 3 : 5)) continue;
    const double sigma_min = Eigen::JacobiSVD<Eigen::MatrixXd>(Eigen::MatrixXd(J)).singularValues()(2);
    if (sigma_min < 2.0 * params_.eps) continue;
    Eigen::VectorXd n(7);
    for (int j = 0; j < 7; ++j) n(j) = noise(rng);
    tau += n;
    ++cases;
    ContactEstimate c;
    estimator_.estimate(model_, data_, tau, params_, c);
    if (c.body != body) continue;
    ++right_link;
    worst_ratio = std::max(worst_ratio, (c.f_W - f).norm() / (n.norm() / sigma_min));
  }
  EXPECT_GE(right_link, 990);
  EXPECT_LE(worst_ratio, 1.0 + 1e-9);
}

TEST_F(ForceEstimation, NoContactBelowThresholdsAndOnTheFirstLink) {
  std::mt19937 rng(3);
  core::Jacobian3 J;
  for (int trial = 0; trial < 1000; ++trial) {
    core::forwardKinematics(model_, data_, randomQ(rng));
    ContactEstimate c;
    // A push at the end of link_1 lies on the a1 axis: no torque, nothing to detect.
    const Eigen::VectorXd tau = torques(1, randomForce(rng, 5.0, 50.0), J);
    estimator_.estimate(model_, data_, tau, params_, c);
    EXPECT_FALSE(c.in_contact);
    Eigen::VectorXd small = 0.5 * params_.torque_threshold;
    estimator_.estimate(model_, data_, small, params_, c);
    EXPECT_FALSE(c.in_contact);
    EXPECT_EQ(c.f_W.norm(), 0.0);
  }
}

TEST_F(ForceEstimation, SignConventionForceOnTheRobot) {
  // Near home, 10 N pushing the flange towards +y: tau = J^T f, f = force on the robot.
  Eigen::VectorXd q(7);
  q << 0.1, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  core::forwardKinematics(model_, data_, q);
  core::Jacobian3 J;
  const core::Vector3 f(0.0, 10.0, 0.0);
  const Eigen::VectorXd tau = torques(7, f, J);
  ContactEstimate c;
  estimator_.estimate(model_, data_, tau, params_, c);
  EXPECT_EQ(c.body, 7);
  EXPECT_NEAR((c.f_W - f).norm(), 0.0, 1e-9);
  // Home is planar: a push along the flange axis loads a2 and a4 only, reported on link_4
  // (documented ambiguity), with a force that explains the torques.
  q(0) = 0.0;
  core::forwardKinematics(model_, data_, q);
  const Eigen::VectorXd tau_axial = torques(7, core::Vector3(0.0, 0.0, -10.0), J);
  estimator_.estimate(model_, data_, tau_axial, params_, c);
  EXPECT_EQ(c.body, 4);
  EXPECT_LT(c.residual, 0.01);
}

TEST_F(ForceEstimation, EstimateDoesNotAllocate) {
  std::mt19937 rng(4);
  core::forwardKinematics(model_, data_, randomQ(rng));
  core::Jacobian3 J;
  const Eigen::VectorXd tau = torques(5, core::Vector3(3, -8, 12), J);
  ContactEstimate c;
  test::AllocationCounter counter;
  for (int k = 0; k < 1000; ++k) estimator_.estimate(model_, data_, tau, params_, c);
  EXPECT_EQ(counter.allocations(), 0);
}

}  // namespace
}  // namespace kitt::controller
