// The URDF in robots/ against the published DH tables of the LWR 4+: they must give the same
// flange pose at any configuration.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "kitt/core/kinematics.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::core {
namespace {

// Standard DH: T = Rz(theta) Tz(d) Tx(a) Rx(alpha).
Isometry3 standardDh(double a, double alpha, double d, double theta) {
  Isometry3 T = Isometry3::Identity();
  T.rotate(Eigen::AngleAxisd(theta, Vector3::UnitZ()));
  T.translate(Vector3(0, 0, d));
  T.translate(Vector3(a, 0, 0));
  T.rotate(Eigen::AngleAxisd(alpha, Vector3::UnitX()));
  return T;
}

// Modified DH (Khalil-Kleinfinger): T = Rx(alpha) Tx(a) Rz(theta) Tz(r).
Isometry3 modifiedDh(double a, double alpha, double r, double theta) {
  Isometry3 T = Isometry3::Identity();
  T.rotate(Eigen::AngleAxisd(alpha, Vector3::UnitX()));
  T.translate(Vector3(a, 0, 0));
  T.rotate(Eigen::AngleAxisd(theta, Vector3::UnitZ()));
  T.translate(Vector3(0, 0, r));
  return T;
}

constexpr double kPi2 = M_PI / 2.0;

TEST(LwrModel, UrdfMatchesStandardAndModifiedDhTables) {
  const KinematicModel model =
      KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  KinematicData data(model);
  const double std_alpha[7] = {kPi2, -kPi2, -kPi2, kPi2, kPi2, -kPi2, 0};
  const double std_d[7] = {0.3105, 0, 0.4, 0, 0.39, 0, 0.078};
  const double mod_alpha[7] = {0, kPi2, -kPi2, -kPi2, kPi2, kPi2, -kPi2};
  const double mod_r[7] = {0.3105, 0, 0.4, 0, 0.39, 0, 0.078};
  std::mt19937 rng(7);
  double worst_position = 0.0;
  for (int trial = 0; trial < 1000; ++trial) {
    Eigen::VectorXd q(7);
    for (int j = 0; j < 7; ++j) {
      const JointLimits& l = model.jointLimits(j);
      q(j) = std::uniform_real_distribution<double>(l.lower, l.upper)(rng);
    }
    forwardKinematics(model, data, q);
    const Isometry3 X_WT = tipPose(model, data);
    Isometry3 T_std = Isometry3::Identity();
    Isometry3 T_mod = Isometry3::Identity();
    for (int j = 0; j < 7; ++j) {
      T_std = T_std * standardDh(0, std_alpha[j], std_d[j], q(j));
      T_mod = T_mod * modifiedDh(0, mod_alpha[j], mod_r[j], q(j));
    }
    // The modified-DH last frame sits at the wrist; the flange is r7 further along its z.
    const double e_std = (X_WT.translation() - T_std.translation()).norm();
    const double e_mod = (X_WT.translation() - T_mod.translation()).norm();
    worst_position = std::max({worst_position, e_std, e_mod});
    ASSERT_LE(e_std, 1e-9) << "trial " << trial;
    ASSERT_LE(e_mod, 1e-9) << "trial " << trial;
    ASSERT_TRUE(X_WT.linear().isApprox(T_std.linear(), 1e-9)) << "trial " << trial;
    ASSERT_TRUE(X_WT.linear().isApprox(T_mod.linear(), 1e-9)) << "trial " << trial;
  }
  RecordProperty("worst_position_error_m", std::to_string(worst_position));
}

TEST(LwrModel, LimitsAreTheDataSheetValues) {
  const KinematicModel model =
      KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  const double deg = M_PI / 180.0;
  const double pos[7] = {170, 120, 170, 120, 170, 120, 170};
  const double vel[7] = {110, 110, 128, 128, 204, 184, 184};
  const double eff[7] = {176, 176, 100, 100, 100, 38, 38};
  for (int j = 0; j < 7; ++j) {
    EXPECT_NEAR(model.jointLimits(j).upper, pos[j] * deg, 1e-8);
    EXPECT_NEAR(model.jointLimits(j).lower, -pos[j] * deg, 1e-8);
    EXPECT_NEAR(model.jointLimits(j).velocity, vel[j] * deg, 1e-8);
    EXPECT_EQ(model.jointLimits(j).effort, eff[j]);
  }
}

}  // namespace
}  // namespace kitt::core
