#pragma once
/// @file
/// Loading the controller's configuration from YAML files: ControllerParams
/// (robots/controller.yaml; the robot configuration is kitt/config/robot_config.hpp). Part of
/// kitt_controller_node (yaml-cpp stays out of the core). Setup only: not RT-safe.

#include <string>

#include "kitt/controller/params.hpp"

namespace kitt::controller {

/// Load from a YAML file (flat keys as the field names of ControllerParams; force thresholds as
/// `contact_thresholds: [..]`, TTC as `ttc_order`, `ttc_pole`). Missing keys keep their
/// defaults; unknown keys are an error. @throws core::ConfigError naming the file, the key, the
/// value and the limit.
ControllerParams loadParams(const std::string& path, int num_joints);

}  // namespace kitt::controller
