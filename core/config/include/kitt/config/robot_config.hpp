#pragma once
/// @file
/// The robot configuration (robots/lwr4plus.yaml, robots/test_arm7.yaml, a scenario's
/// robot_task.yaml): which URDF, which chain of it, and the home pose. One loader for every
/// process (kitt-sim, kitt-controller, kitt-fri, kitt-console). Setup only: not RT-safe.

#include <string>
#include <vector>

namespace kitt::config {

/// Contents of a robot configuration file.
struct RobotConfig {
  std::string urdf;          ///< path; a relative one in the file is taken from the file's folder
  std::string base_link;     ///< base frame of the chain = the world frame of every kitt message
  std::string tip_link;      ///< the flange
  std::vector<double> home;  ///< rad, one per joint of the chain (the simulator's start pose)
};

/// Loads a robot configuration: keys urdf, base_link, tip_link (strings) and home (a list of
/// finite angles, rad). @throws core::ConfigError naming the file, the key and what was wrong.
RobotConfig loadRobotConfig(const std::string& path);

}  // namespace kitt::config
