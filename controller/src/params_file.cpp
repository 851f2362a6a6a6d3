#include "kitt/controller/params_file.hpp"

#include <cmath>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "kitt/core/check.hpp"

namespace kitt::controller {

ControllerParams loadParams(const std::string& path, int num_joints) {
  ControllerParams p = defaultParams(num_joints);
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw core::ConfigError("controller config '" + path + "': " + e.what());
  }
  if (!root.IsMap()) throw core::ConfigError("controller config '" + path + "': expected a map");
  for (const auto& item : root) {
    const std::string key = item.first.as<std::string>();
    try {
      if (key == "contact_thresholds" || key == "home") {
        const auto values = item.second.as<std::vector<double>>();
        if (static_cast<int>(values.size()) != num_joints) {
          throw core::ConfigError("controller config '" + path + "': '" + key + "' has " +
                                  std::to_string(values.size()) + " values, expected " +
                                  std::to_string(num_joints));
        }
        core::JointVector& target = key == "home" ? p.home : p.force.torque_threshold;
        for (int j = 0; j < num_joints; ++j) target(j) = values[static_cast<size_t>(j)];
        continue;
      }
      const double v = item.second.as<double>();
      if (key == "ttc_order") {
        if (v != std::floor(v)) throw core::ConfigError(describeParam(key, v, "an integer"));
        p.ttc.order = static_cast<int>(v);
      } else if (key == "position_margin") {
        p.position_margin = v;
      } else if (key == "max_dt") {
        p.max_dt = v;
      } else if (key == "step_budget") {
        p.step_budget = v;
      } else if (key == "approach_min_time") {
        p.approach_min_time = v;
      } else if (key == "home_speed") {
        p.home_speed = v;
      } else if (key == "home_min_time") {
        p.home_min_time = v;
      } else if (key == "record_period") {
        p.record_period = v;
      } else if (key == "max_record_time") {
        p.max_record_time = v;
      } else if (key == "impedance_joint_damping") {
        p.impedance_joint_damping = v;
      } else if (key == "joint_impedance") {
        if (v != 0.0 && v != 1.0) {
          throw core::ConfigError("controller config '" + path + "': " +
                                  describeParam(key, v, "0 or 1"));
        }
        p.joint_impedance = v != 0.0;
      } else if (key == "teach_stiffness") {
        p.teach_stiffness = v;
      } else if (key == "teach_damping") {
        p.teach_damping = v;
      } else if (key == "execute_stiffness") {
        p.execute_stiffness = v;
      } else if (key == "execute_damping") {
        p.execute_damping = v;
      } else if (key == "tare_rest_speed") {
        p.tare_rest_speed = v;
      } else if (key == "tare_max_wait") {
        p.tare_max_wait = v;
      } else if (key == "tare_max_bias") {
        p.tare_max_bias = v;
      } else if (key == "same_point_tolerance") {
        p.force.same_point_tolerance = v;
      } else {
        const SetParamResult r = setParam(p, key, v);
        if (r == SetParamResult::kUnknownName) {
          throw core::ConfigError("controller config '" + path + "': unknown key '" + key + "'");
        }
        if (r == SetParamResult::kInvalidValue) {
          throw core::ConfigError("controller config '" + path + "': " +
                                  describeParam(key, v, "a valid value"));
        }
      }
    } catch (const YAML::Exception& e) {
      throw core::ConfigError("controller config '" + path + "': key '" + key + "': " + e.what());
    }
  }
  try {
    validate(p, num_joints);
  } catch (const core::ConfigError& e) {
    throw core::ConfigError("controller config '" + path + "': " + e.what());
  }
  return p;
}

}  // namespace kitt::controller
