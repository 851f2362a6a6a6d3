#pragma once
/// @file
/// Robot configuration files (robots/*.yaml): which URDF, base and tip links, and the home pose
/// the simulator starts in. Path resolution for the executables.

#include <string>
#include <vector>

namespace kitt::sim {

/// Contents of a robot configuration file.
struct RobotConfig {
  std::string urdf;       ///< resolved path of the URDF (relative paths are relative to the file)
  std::string base_link;
  std::string tip_link;
  std::vector<double> home;  ///< rad, one per joint
};

/// Load a robot configuration (keys urdf, base_link, tip_link, home).
/// @throws core::ConfigError naming the file and the field. RT-safe: no.
RobotConfig loadRobotConfig(const std::string& path);

/// Resolve @p path for an executable: absolute paths and paths that exist relative to the
/// working directory are returned as they are; otherwise the path relative to @p source_dir
/// (the kitt source tree) if that exists; otherwise @p path unchanged.
std::string resolvePath(const std::string& path, const std::string& source_dir);

}  // namespace kitt::sim
