// The robot configuration loader (kitt/config/robot_config.hpp) and the data directory
// (kitt/core/data_dir.hpp) that every executable resolves its file arguments in.

#include <gtest/gtest.h>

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
