// kitt-controller: Task Transition Control of the arm over LCM (see controller/README.md).

#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "kitt/bus/channel_options.hpp"
#include "kitt/bus/bus.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params.hpp"
#include "kitt/config/robot_config.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/data_dir.hpp"
#include "kitt/core/kinematics.hpp"

namespace {

std::atomic<bool> g_stop{false};

void onSignal(int /*sig*/) { g_stop.store(true); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "kitt-controller: Task Transition Control of a 7-joint arm (default KUKA LWR 4+). "
      "Subscribes LWR_STATUS, PRIMITIVE, TEACH_COMMAND; publishes one LWR_COMMAND per status, "
      "TTC_STATUS and DEMONSTRATION."};
  std::string lcm_url;
  std::string robot_path = "robots/lwr4plus.yaml";
  std::string config_path = "robots/controller.yaml";
  std::string urdf;
  std::string base;
  std::string tip;
  app.add_option("--lcm-url", lcm_url, "LCM URL (default: $LCM_DEFAULT_URL or LCM's default)");
  app.add_option("--robot", robot_path, "robot configuration (urdf, base_link, tip_link)")
      ->capture_default_str();
  app.add_option("--config", config_path, "controller configuration (gains, thresholds, limits)")
      ->capture_default_str();
  app.add_option("--urdf", urdf, "URDF of the arm (default: the robot configuration's)");
  app.add_option("--base", base, "base link (default: the robot configuration's base_link)");
  app.add_option("--tip", tip, "tip link (default: the robot configuration's tip_link)");
  kitt::controller::ControllerNodeConfig node_config;
  kitt::bus::addChannelOptions(app, node_config.channels);
  app.add_option("--command-delay", node_config.command_delay,
                 "s of robot time after the first status before the first command (0.3 for "
                 "drake-iiwa-driver, which ends itself on a command within 250 ms)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    const kitt::config::RobotConfig robot =
        kitt::config::loadRobotConfig(kitt::core::resolveDataPath(robot_path));
    const std::string urdf_path = urdf.empty() ? robot.urdf : kitt::core::resolveDataPath(urdf);
    // The robot configuration's tool joined at the tip (kitt/config/robot_config.hpp).
    const kitt::core::KinematicModel model =
        kitt::config::loadArm(robot, urdf.empty() ? "" : urdf_path, base, tip);
    kitt::controller::ControllerParams params =
        kitt::controller::loadParams(kitt::core::resolveDataPath(config_path), model.numJoints());
    // The robot configuration's velocity limit caps the controller's, also for SET_PARAMS.
    if (robot.limits.velocity_scale) {
      params.max_velocity_scale = *robot.limits.velocity_scale;
      if (params.velocity_scale > params.max_velocity_scale) {
        throw kitt::core::ConfigError(
            kitt::controller::describeParam("velocity_scale", params.velocity_scale,
                                            "at most " + std::to_string(params.max_velocity_scale) +
                                                ", limits.velocity_scale of " + robot.path));
      }
    }
    kitt::controller::Controller controller(model, params);

    const std::unique_ptr<lcm::LCM> bus = kitt::bus::open(lcm_url, "kitt-controller");
    lcm::LCM& lcm = *bus;
    kitt::controller::ControllerNode node(lcm, controller, node_config);

    struct sigaction sa {};
    sa.sa_handler = &onSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);

    std::fprintf(stderr, "kitt-controller: %s (%d joints, %s to %s), config %s\n",
                 urdf_path.c_str(), model.numJoints(), model.baseLinkName().c_str(),
                 model.tipLinkName().c_str(), kitt::core::resolveDataPath(config_path).c_str());
    while (!g_stop.load()) {
      // A signal interrupts the wait (handleTimeout < 0 with g_stop set): that is a stop.
      if (lcm.handleTimeout(100) < 0 && !g_stop.load()) {
        std::fprintf(stderr, "kitt-controller: LCM handle failed\n");
        return 1;
      }
    }
    const kitt::controller::NodeStats& s = node.stats();
    const kitt::controller::ControllerCounters& c = controller.counters();
    std::fprintf(stderr,
                 "kitt-controller: %lld statuses, %lld commands, %lld rejected inputs, %lld "
                 "undecodable, %lld rejected commands, %lld limited steps, %lld overruns, max "
                 "step %.1f us, %lld demonstrations, %lld driver holds\n",
                 static_cast<long long>(s.statuses), static_cast<long long>(s.commands_published),
                 static_cast<long long>(c.rejected_inputs), static_cast<long long>(s.undecodable),
                 static_cast<long long>(c.rejected_commands),
                 static_cast<long long>(c.limited_steps), static_cast<long long>(s.overruns),
                 static_cast<double>(s.max_step_ns) * 1e-3,
                 static_cast<long long>(s.demonstrations_published),
                 static_cast<long long>(c.driver_holds));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-controller: %s\n", e.what());
    return 1;
  }
  return 0;
}
