#include "kitt/config/robot_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "kitt/core/check.hpp"

namespace kitt::config {

namespace fs = std::filesystem;

RobotConfig loadRobotConfig(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw core::ConfigError("robot config '" + path + "' cannot be read");
  } catch (const YAML::Exception& e) {
    throw core::ConfigError("robot config '" + path + "': not valid YAML: " + e.what());
  }
  auto text = [&](const char* key) {
    const YAML::Node n = root[key];
    if (!n || !n.IsScalar()) {
      throw core::ConfigError("robot config '" + path + "': " + key + ": expected a string");
    }
    return n.Scalar();
  };
  RobotConfig c;
  const fs::path urdf(text("urdf"));
  c.urdf = urdf.is_absolute() ? urdf.string() : (fs::path(path).parent_path() / urdf).string();
  c.base_link = text("base_link");
  c.tip_link = text("tip_link");
  const YAML::Node home = root["home"];
  if (!home || !home.IsSequence()) {
    throw core::ConfigError("robot config '" + path + "': home: expected a list of joint "
                            "angles (rad)");
  }
  for (size_t i = 0; i < home.size(); ++i) {
    double v = std::numeric_limits<double>::quiet_NaN();
    try {
      v = home[i].as<double>();
    } catch (const YAML::Exception&) {
      v = std::numeric_limits<double>::quiet_NaN();
    }
    if (!std::isfinite(v)) {
      const std::string given = home[i].IsScalar() ? "'" + home[i].Scalar() + "'" : "not a number";
      throw core::ConfigError("robot config '" + path + "': home[" + std::to_string(i) +
                              "] = " + given + ": expected a finite angle (rad)");
    }
    c.home.push_back(v);
  }
  return c;
}

}  // namespace kitt::config
