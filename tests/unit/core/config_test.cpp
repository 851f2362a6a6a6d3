// The robot configuration loader (kitt/config/robot_config.hpp) and the data directory
// (kitt/core/data_dir.hpp) that every executable resolves its file arguments in.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "kitt/config/robot_config.hpp"
#include "kitt/core/check.hpp"
#include "kitt/core/data_dir.hpp"
#include "kitt/test/paths.hpp"

namespace fs = std::filesystem;
using kitt::config::loadRobotConfig;
using kitt::core::ConfigError;

class TempDir : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("kitt_config_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    ::unsetenv("KITT_DATA_DIR");
    fs::remove_all(dir_);
  }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p;
  }
  // The message of the ConfigError that loading @p path throws ("" when none is thrown).
  static std::string errorOf(const fs::path& path) {
    try {
      (void)loadRobotConfig(path.string());
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST(RobotConfig, LoadsTheLwrConfiguration) {
  const auto c = loadRobotConfig(kitt::test::sourcePath("robots/lwr4plus.yaml"));
  EXPECT_EQ(c.urdf, kitt::test::sourcePath("robots/lwr4plus.urdf"));
  EXPECT_EQ(c.base_link, "link_0");
  EXPECT_EQ(c.tip_link, "link_7");
  ASSERT_EQ(c.home.size(), 7u);
  EXPECT_DOUBLE_EQ(c.home[3], -1.6);
}

TEST_F(TempDir, RelativeUrdfIsTakenFromTheFilesFolder) {
  const fs::path p = write("cell/arm.yaml",
                           "urdf: ../robots/arm.urdf\nbase_link: b\ntip_link: t\nhome: [0, 1]\n");
  EXPECT_EQ(loadRobotConfig(p.string()).urdf, (dir_ / "cell" / "../robots/arm.urdf").string());
  const fs::path q = write("abs.yaml", "urdf: /opt/arm.urdf\nbase_link: b\ntip_link: t\nhome: []\n");
  EXPECT_EQ(loadRobotConfig(q.string()).urdf, "/opt/arm.urdf");
}

TEST_F(TempDir, ErrorsNameTheFileTheKeyAndTheValue) {
  EXPECT_EQ(errorOf(dir_ / "none.yaml"), "robot config '" + (dir_ / "none.yaml").string() +
                                             "' cannot be read");
  const fs::path no_tip = write("no_tip.yaml", "urdf: a.urdf\nbase_link: b\nhome: [0]\n");
  EXPECT_EQ(errorOf(no_tip), "robot config '" + no_tip.string() + "': tip_link: expected a string");
  const fs::path bad_home =
      write("bad_home.yaml", "urdf: a.urdf\nbase_link: b\ntip_link: t\nhome: [0, 1, abc]\n");
  EXPECT_EQ(errorOf(bad_home), "robot config '" + bad_home.string() +
                                   "': home[2] = 'abc': expected a finite angle (rad)");
  const fs::path nan_home =
      write("nan_home.yaml", "urdf: a.urdf\nbase_link: b\ntip_link: t\nhome: [.nan]\n");
  EXPECT_NE(errorOf(nan_home).find("home[0] = '.nan': expected a finite angle"), std::string::npos);
  const fs::path no_home = write("no_home.yaml", "urdf: a.urdf\nbase_link: b\ntip_link: t\n");
  EXPECT_NE(errorOf(no_home).find("home: expected a list of joint angles"), std::string::npos);
  const fs::path not_yaml = write("bad.yaml", "urdf: [unclosed\n");
  EXPECT_NE(errorOf(not_yaml).find("not valid YAML"), std::string::npos);
}

TEST_F(TempDir, DataPathsResolveInKittDataDir) {
  write("data/robots/x.yaml", "x: 1\n");
  ::setenv("KITT_DATA_DIR", (dir_ / "data").c_str(), 1);
  EXPECT_EQ(kitt::core::dataDir(), dir_ / "data");
  EXPECT_EQ(kitt::core::resolveDataPath("robots/x.yaml"), (dir_ / "data/robots/x.yaml").string());
  // Absolute, empty, and missing everywhere: unchanged (the opener names what was given).
  EXPECT_EQ(kitt::core::resolveDataPath("/abs/x.yaml"), "/abs/x.yaml");
  EXPECT_EQ(kitt::core::resolveDataPath(""), "");
  EXPECT_EQ(kitt::core::resolveDataPath("robots/missing.yaml"), "robots/missing.yaml");
  // A path that exists relative to the working directory wins over the data directory.
  const fs::path cwd = fs::current_path();
  write("robots/x.yaml", "x: 2\n");
  fs::current_path(dir_);
  EXPECT_EQ(kitt::core::resolveDataPath("robots/x.yaml"), "robots/x.yaml");
  fs::current_path(cwd);
}

TEST_F(TempDir, ABadKittDataDirIsNamed) {
  ::setenv("KITT_DATA_DIR", (dir_ / "nowhere").c_str(), 1);
  try {
    (void)kitt::core::dataDir();
    FAIL() << "no error for a KITT_DATA_DIR that does not exist";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "KITT_DATA_DIR='" + (dir_ / "nowhere").string() + "' is not a directory");
  }
}

TEST(DataDir, TheBuildTreeHasOneBesideTheTests) {
  ::unsetenv("KITT_DATA_DIR");
  // build/tests/<test> -> build/share/kitt, whose robots/ is the source tree's.
  const fs::path d = kitt::core::dataDir();
  ASSERT_FALSE(d.empty());
  EXPECT_EQ(d, (fs::path(kitt::test::binDir()).parent_path() / "share" / "kitt").lexically_normal());
  EXPECT_TRUE(fs::equivalent(d / "robots" / "lwr4plus.urdf",
                             kitt::test::sourcePath("robots/lwr4plus.urdf")));
}

// The tool block (issue 20, item 4): joined to the URDF chain at load time (its mass lumped into
// the last body, the TCP the new tip), the KRC's $TOOL / $LOAD computed for it, a krc block that
// does not match named with the value to set, and bad tool data named.
class ToolConfig : public TempDir {
 protected:
  std::string robot(const std::string& extra) {
    return "urdf: " + kitt::test::lwrUrdfPath() +
           "\nbase_link: link_0\ntip_link: link_7\nhome: [0, 0.85, 0, -1.6, 0, 0.7, 0]\n" + extra;
  }
  static constexpr const char* kTool =
      "tool:\n  name: gripper\n  mass: 0.8\n  com: [0.0, 0.0, 0.05]\n"
      "  inertia: [0.002, 0.002, 0.001, 0, 0, 0]\n"
      "  tcp: {xyz: [0.0, 0.01, 0.12], rpy: [0, 0, 0.7853981633974483]}\n";
};

TEST_F(ToolConfig, TheToolIsJoinedToTheChainAtLoadTime) {
  const auto rc = loadRobotConfig(write("robot.yaml", robot(kTool)).string());
  ASSERT_TRUE(rc.tool.has_value());
  const kitt::core::KinematicModel bare =
      kitt::core::KinematicModel::fromUrdfFile(rc.urdf, rc.base_link, rc.tip_link);
  const kitt::core::KinematicModel arm = kitt::config::loadArm(rc);
  EXPECT_EQ(arm.numJoints(), 7);
  EXPECT_EQ(arm.links().back().name, "kitt_tcp");
  EXPECT_NEAR(arm.bodyInertial(7).mass, bare.bodyInertial(7).mass + 0.8, 1e-12);
  // The lumped centre of mass: the mass-weighted mean of link 7's and the tool's (flange frame).
  const kitt::core::Vector3 com_expected =
      (bare.bodyInertial(7).mass * bare.bodyInertial(7).com_B +
       0.8 * (arm.link(arm.linkIndex("kitt_tool")).X_BL * kitt::core::Vector3(0, 0, 0.05))) /
      (bare.bodyInertial(7).mass + 0.8);
  EXPECT_LT((arm.bodyInertial(7).com_B - com_expected).norm(), 1e-12);
  // The tip is the TCP: the flange pose times the TCP offset.
  Eigen::VectorXd q(7);
  q << 0.3, 0.85, -0.2, -1.6, 0.4, 0.7, 0.5;
  kitt::core::KinematicData d_bare(bare);
  kitt::core::KinematicData d_arm(arm);
  kitt::core::forwardKinematics(bare, d_bare, q);
  kitt::core::forwardKinematics(arm, d_arm, q);
  const Eigen::Isometry3d X_WF = kitt::core::tipPose(bare, d_bare);
  const Eigen::Isometry3d X_WT = kitt::core::tipPose(arm, d_arm);
  const kitt::core::Vector3 p_FT = X_WF.inverse() * X_WT.translation();
  EXPECT_LT((p_FT - kitt::core::Vector3(0.0, 0.01, 0.12)).norm(), 1e-12);
  const double yaw = std::atan2((X_WF.linear().transpose() * X_WT.linear())(1, 0),
                                (X_WF.linear().transpose() * X_WT.linear())(0, 0));
  EXPECT_NEAR(yaw, M_PI / 4.0, 1e-12);
  // No tool: the URDF as it is.
  const auto plain = loadRobotConfig(write("plain.yaml", robot("")).string());
  EXPECT_EQ(kitt::config::loadArm(plain).links().back().name, "link_7");
}

TEST_F(ToolConfig, TheKrcValuesAndAMismatchNamed) {
  const auto rc = loadRobotConfig(write("robot.yaml", robot(kTool)).string());
  const kitt::config::KrcToolLoad v = kitt::config::krcValues(*rc.tool);
  EXPECT_NEAR(v.tool[1], 10.0, 1e-9);   // Y mm
  EXPECT_NEAR(v.tool[2], 120.0, 1e-9);  // Z mm
  EXPECT_NEAR(v.tool[3], 45.0, 1e-9);   // A deg (about z)
  EXPECT_NEAR(v.load_mass, 0.8, 1e-12);
  EXPECT_NEAR(v.load_cm[2], 50.0, 1e-9);
  EXPECT_NEAR(v.load_j[2], 0.001, 1e-12);
  EXPECT_NE(kitt::config::formatKrc(v).find("$TOOL = {X 0.0, Y 10.0, Z 120.0, A 45.0, B 0.0, C 0.0}"),
            std::string::npos)
      << kitt::config::formatKrc(v);
  // A matching krc block loads; a wrong $LOAD.M is named with what to set.
  const std::string krc_ok =
      "krc:\n  tool: [0, 10, 120, 45, 0, 0]\n  load: {mass: 0.8, cm: [0, 0, 50, 0, 0, 0], "
      "j: [0.002, 0.002, 0.001]}\n";
  EXPECT_NO_THROW(loadRobotConfig(write("ok.yaml", robot(std::string(kTool) + krc_ok)).string()));
  std::string krc_bad = krc_ok;
  krc_bad.replace(krc_bad.find("mass: 0.8"), 9, "mass: 0.6");
  const std::string e = errorOf(write("bad.yaml", robot(std::string(kTool) + krc_bad)));
  EXPECT_NE(e.find("krc.load.mass = 0.6 kg: expected 0.8 kg within 0.01 (set $LOAD.M = 0.8"),
            std::string::npos)
      << e;
  // Products of inertia: principal moments and axes.
  std::string tilted = kTool;
  tilted.replace(tilted.find("[0.002, 0.002, 0.001, 0, 0, 0]"), 30, "[0.003, 0.003, 0.002, 0.0005, 0, 0]");
  const auto rt = loadRobotConfig(write("tilted.yaml", robot(tilted)).string());
  const kitt::config::KrcToolLoad vt = kitt::config::krcValues(*rt.tool);
  EXPECT_NEAR(vt.load_j[0] + vt.load_j[1] + vt.load_j[2], 0.008, 1e-12) << "the trace";
  // Each principal axis on the flange axis it is closest to: x and y turned 45 deg about z.
  EXPECT_NEAR(vt.load_j[0], 0.0025, 1e-12);
  EXPECT_NEAR(vt.load_j[1], 0.0035, 1e-12);
  EXPECT_NEAR(vt.load_j[2], 0.002, 1e-12);
  EXPECT_NEAR(std::fabs(vt.load_cm[3]), 45.0, 1e-9);
  // The KRC's principal frame (A, B, C: Rz Ry Rx) and moments give back the tool's inertia.
  const double deg = M_PI / 180.0;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(vt.load_cm[3] * deg, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(vt.load_cm[4] * deg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(vt.load_cm[5] * deg, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  Eigen::Matrix3d I_F;
  I_F << 0.003, 0.0005, 0.0, 0.0005, 0.003, 0.0, 0.0, 0.0, 0.002;
  const Eigen::Matrix3d back =
      R * Eigen::Vector3d(vt.load_j[0], vt.load_j[1], vt.load_j[2]).asDiagonal() * R.transpose();
  EXPECT_LT((back - I_F).cwiseAbs().maxCoeff(), 1e-9) << back;
}

TEST_F(ToolConfig, BadToolDataIsNamed) {
  auto error = [&](const std::string& from, const std::string& to) {
    std::string t = kTool;
    t.replace(t.find(from), from.size(), to);
    return errorOf(write("t.yaml", robot(t)));
  };
  EXPECT_NE(error("mass: 0.8", "mass: -1").find("tool.mass = -1 kg: expected [0, 20] kg"),
            std::string::npos);
  EXPECT_NE(error("[0.002, 0.002, 0.001, 0, 0, 0]", "[0.002, 0.002, 0.01, 0, 0, 0]")
                .find("tool.inertia = principal moments"),
            std::string::npos);
  EXPECT_NE(error("com: [0.0, 0.0, 0.05]", "com: [0.0, 0.05]")
                .find("tool.com = 2 values: expected a list of 3 numbers"),
            std::string::npos);
  EXPECT_NE(error("  name: gripper\n", "  name: gripper\n  colour: red\n")
                .find("tool.colour = (unknown key)"),
            std::string::npos);
  EXPECT_NE(errorOf(write("k.yaml", robot("krc:\n  tool: [0, 0, 0, 0, 0, 0]\n")))
                .find("krc = (given): expected a tool block"),
            std::string::npos);
}

TEST_F(ToolConfig, TheCellsLimitsAreReadAndRangeChecked) {
  const auto rc = loadRobotConfig(
      write("l.yaml", robot("limits: {velocity_scale: 0.2, ext_torque_fraction: 0.3}\n")).string());
  ASSERT_TRUE(rc.limits.velocity_scale.has_value());
  EXPECT_EQ(*rc.limits.velocity_scale, 0.2);
  EXPECT_EQ(*rc.limits.ext_torque_fraction, 0.3);
  EXPECT_FALSE(rc.limits.max_stiffness.has_value());
  EXPECT_NE(errorOf(write("b.yaml", robot("limits: {velocity_scale: 1.5}\n")))
                .find("limits.velocity_scale = 1.5: expected (0, 1]"),
            std::string::npos);
  EXPECT_NE(errorOf(write("u.yaml", robot("limits: {speed: 1}\n"))).find("limits.speed = (unknown key)"),
            std::string::npos);
}
