#pragma once
/// @file
/// Loading the controller's configuration from YAML files: ControllerParams
/// (robots/controller.yaml) and the robot configuration (robots/lwr4plus.yaml). Part of
/// kitt_controller_node (yaml-cpp stays out of the core). Setup only: not RT-safe.

#include <string>

#include "kitt/controller/params.hpp"

namespace kitt::controller {

/// Load from a YAML file (flat keys as the field names of ControllerParams; force thresholds as
/// `contact_thresholds: [..]`, TTC as `ttc_order`, `ttc_pole`). Missing keys keep their
/// defaults; unknown keys are an error. @throws core::ConfigError naming the file, the key, the
/// value and the limit.
ControllerParams loadParams(const std::string& path, int num_joints);

/// A robot configuration: which URDF and which chain of it.
struct RobotConfig {
  std::string urdf;       ///< path, relative ones taken from the configuration file's folder
  std::string base_link;
  std::string tip_link;
};

/// Load a robot configuration (keys urdf, base_link, tip_link). @throws core::ConfigError naming
/// the file and the missing key or the YAML error.
RobotConfig loadRobotConfig(const std::string& path);

}  // namespace kitt::controller
