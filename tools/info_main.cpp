// kitt-info: print the kinematic chain of a URDF as kitt loads it.

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <exception>
#include <optional>
#include <string>

#include "kitt/config/robot_config.hpp"
#include "kitt/core/data_dir.hpp"
#include "kitt/core/kinematics.hpp"

int main(int argc, char** argv) {
  CLI::App app{"kitt-info: print the kinematic chain of a URDF as kitt loads it"};
  std::string urdf = "robots/lwr4plus.urdf";
  std::string base = "link_0";
  std::string tip = "link_7";
  app.add_option("--urdf", urdf, "robot description (URDF)")->capture_default_str();
  app.add_option("--base", base, "base link name")->capture_default_str();
  app.add_option("--tip", tip, "tip link name")->capture_default_str();
  std::string config_path;
  app.add_option("--config", config_path,
                 "robot configuration (urdf, base_link, tip_link, tool): its chain with the tool "
                 "joined, and the KRC's $TOOL / $LOAD for the tool (overrides --urdf/--base/--tip)");
  CLI11_PARSE(app, argc, argv);
  try {
    using kitt::core::KinematicModel;
    urdf = kitt::core::resolveDataPath(urdf);
    std::optional<kitt::config::RobotConfig> rc;
    if (!config_path.empty()) {
      rc = kitt::config::loadRobotConfig(kitt::core::resolveDataPath(config_path));
      urdf = rc->urdf;
      base = rc->base_link;
      tip = rc->tool ? "kitt_tcp (" + rc->tip_link + " + tool '" + rc->tool->name + "')"
                     : rc->tip_link;
    }
    const KinematicModel model =
        rc ? kitt::config::loadArm(*rc) : KinematicModel::fromUrdfFile(urdf, base, tip);
    constexpr double kDeg = 180.0 / M_PI;
    std::printf("%s: chain %s -> %s, joints: %d\n", urdf.c_str(), base.c_str(), tip.c_str(),
                model.numJoints());
    std::printf("  %-10s %-10s %10s %10s %10s %8s %8s\n", "joint", "child", "lower", "upper",
                "vel", "effort", "mass");
    for (int j = 0; j < model.numJoints(); ++j) {
      const auto& l = model.jointLimits(j);
      std::printf("  %-10s %-10s %8.1f d %8.1f d %6.1f d/s %6.1f Nm %6.3f kg\n",
                  model.jointName(j).c_str(), model.bodyName(j + 1).c_str(), l.lower * kDeg,
                  l.upper * kDeg, l.velocity * kDeg, l.effort, model.bodyInertial(j + 1).mass);
    }
    kitt::core::KinematicData data(model);
    kitt::core::forwardKinematics(model, data, Eigen::VectorXd::Zero(model.numJoints()));
    const kitt::core::Vector3 p = kitt::core::tipPose(model, data).translation();
    std::printf("tip position at home (q = 0): [%.4f, %.4f, %.4f] m\n", p.x(), p.y(), p.z());
    if (rc && rc->tool) {
      std::printf("tool '%s': %.3f kg; set on the KRC:\n%s", rc->tool->name.c_str(),
                  rc->tool->mass, kitt::config::formatKrc(kitt::config::krcValues(*rc->tool)).c_str());
      if (rc->krc) std::printf("the configuration's krc block matches\n");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-info: %s\n", e.what());
    return 1;
  }
  return 0;
}
