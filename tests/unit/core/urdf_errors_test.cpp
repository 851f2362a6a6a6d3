// Every rejection path of the URDF loader, with its message.

#include <gtest/gtest.h>

#include <string>

#include "kitt/core/check.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::core {
namespace {

// A two-joint chain; pieces of it are replaced to make each error.
std::string urdf(const std::string& joint2_type = "revolute",
                 const std::string& joint2_limit =
                     R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)",
                 const std::string& link2_inertial =
                     R"(<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>)",
                 const std::string& extra = "", const std::string& joint2_axis = "0 1 0") {
  return R"(<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/>
  </joint>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j2" type=")" +
         joint2_type + R"(">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3"/><axis xyz=")" +
         joint2_axis + R"("/>
    )" + joint2_limit +
         R"(
  </joint>
  <link name="l2">)" +
         link2_inertial + R"(</link>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="tcp"/><origin xyz="0 0 0.2"/></joint>
  <link name="tcp"><inertial><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  )" + extra +
         R"(
</robot>)";
}

KinematicModel load(const std::string& xml, const std::string& tip = "tcp") {
  return KinematicModel::fromUrdfString(xml, "base", tip, "test.urdf");
}

TEST(UrdfErrors, ValidChainLoadsAndFoldsTheFixedTool) {
  const KinematicModel m = load(urdf());
  EXPECT_EQ(m.numJoints(), 2);
  EXPECT_EQ(m.tipLinkName(), "tcp");
  EXPECT_EQ(m.link(m.tipLink()).body, 2);
  EXPECT_NEAR(m.bodyInertial(2).mass, 1.5, 1e-15);
  // COM of l2 (origin) and tcp (0.2 above) lumped: 0.5*0.2/1.5.
  EXPECT_NEAR(m.bodyInertial(2).com_B.z(), 0.2 / 3.0, 1e-15);
  KinematicData d(m);
  forwardKinematics(m, d, Eigen::Vector2d(0, 0));
  EXPECT_NEAR(tipPose(m, d).translation().z(), 0.6, 1e-15);
}

TEST(UrdfErrors, MissingFile) {
  KITT_EXPECT_THROW_MSG(KinematicModel::fromUrdfFile("/nonexistent/robot.urdf", "a", "b"),
                        "/nonexistent/robot.urdf: cannot open URDF file");
}

TEST(UrdfErrors, ParseError) {
  KITT_EXPECT_THROW_MSG(load("<robot name='x'><link name='a'></robot>"),
                        "test.urdf: URDF parse error");
}

TEST(UrdfErrors, UnknownLinks) {
  KITT_EXPECT_THROW_MSG(KinematicModel::fromUrdfString(urdf(), "nope", "tcp", "test.urdf"),
                        "test.urdf: base link 'nope' not found");
  KITT_EXPECT_THROW_MSG(load(urdf(), "nope"), "test.urdf: tip link 'nope' not found");
}

TEST(UrdfErrors, TipNotBelowBase) {
  KITT_EXPECT_THROW_MSG(KinematicModel::fromUrdfString(urdf(), "l2", "l1", "test.urdf"),
                        "tip link 'l1' is not below base link 'l2'");
}

TEST(UrdfErrors, RevoluteJointWithoutLimitsIsAParseError) {
  // urdfdom itself refuses a revolute joint without <limit>; its reason is passed on.
  KITT_EXPECT_THROW_MSG(load(urdf("revolute", "")), "test.urdf: URDF parse error");
}

TEST(UrdfErrors, ContinuousJointWithoutLimits) {
  KITT_EXPECT_THROW_MSG(load(urdf("continuous", "")),
                        "test.urdf: joint 'j2': no <limit>; velocity and effort limits are required");
}

TEST(UrdfErrors, ContinuousJointIsSupported) {
  const KinematicModel m =
      load(urdf("continuous", R"(<limit effort="10" velocity="2"/>)"));
  EXPECT_EQ(m.jointType(1), JointType::kContinuous);
  EXPECT_TRUE(std::isinf(m.jointLimits(1).upper));
  EXPECT_EQ(m.jointLimits(1).velocity, 2.0);
}

TEST(UrdfErrors, BadLimitValues) {
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="1" upper="-1" effort="10" velocity="1"/>)")),
      "joint 'j2' <limit>: lower (1) must be < upper (-1)");
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="10" velocity="0"/>)")),
      "joint 'j2' <limit>: velocity must be > 0, got 0");
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="-3" velocity="1"/>)")),
      "joint 'j2' <limit>: effort must be > 0, got -3");
}

TEST(UrdfErrors, UnsupportedJointTypes) {
  KITT_EXPECT_THROW_MSG(
      load(urdf("prismatic", R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)")),
      "joint 'j2': type prismatic is not supported");
  KITT_EXPECT_THROW_MSG(load(urdf("floating", "")), "joint 'j2': type floating is not supported");
}

TEST(UrdfErrors, ZeroAxis) {
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)",
                R"(<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>)",
                "", "0 0 0")),
      "joint 'j2' <axis>: must be a non-zero vector");
}

TEST(UrdfErrors, MassWithoutInertia) {
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)",
                R"(<inertial><mass value="2"/></inertial>)")),
      "link 'l2' <inertial>: has mass 2 kg but no <inertia>");
}

TEST(UrdfErrors, NonPositiveDefiniteInertia) {
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)",
                R"(<inertial><mass value="1"/><inertia ixx="0.01" iyy="-0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>)")),
      "link 'l2' <inertial>: inertia is not positive definite");
}

TEST(UrdfErrors, NegativeMass) {
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)",
                R"(<inertial><mass value="-1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>)")),
      "link 'l2' <inertial>: mass must be finite and >= 0, got -1");
}

TEST(UrdfErrors, MovableBranchOffTheChain) {
  const std::string branch = R"(
  <joint name="side" type="revolute"><parent link="l1"/><child link="side_link"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="side_link"/>)";
  KITT_EXPECT_THROW_MSG(
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)",
                R"(<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>)",
                branch)),
      "joint 'side' branches off the chain at link 'l1' and is movable");
}

TEST(UrdfErrors, FixedBranchIsLumped) {
  const std::string sensor = R"(
  <joint name="cam_mount" type="fixed"><parent link="l1"/><child link="cam"/>
    <origin xyz="0.1 0 0"/></joint>
  <link name="cam"><inertial><mass value="0.25"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>)";
  const KinematicModel m =
      load(urdf("revolute", R"(<limit lower="-1" upper="1" effort="10" velocity="1"/>)",
                R"(<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>)",
                sensor));
  EXPECT_NEAR(m.bodyInertial(1).mass, 1.25, 1e-15);
  EXPECT_NEAR(m.bodyInertial(1).com_B.x(), 0.025 / 1.25, 1e-15);
}

TEST(UrdfErrors, UnknownLinkOnTheChain) {
  const KinematicModel m = load(urdf());
  KITT_EXPECT_THROW_MSG(m.linkIndex("elbow"), "link 'elbow' is not on the chain");
  EXPECT_EQ(m.findLink("elbow"), -1);
}

}  // namespace
}  // namespace kitt::core
