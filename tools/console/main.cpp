// kitt-console: a web console of a kitt bus (tools/console/README.md).

#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "console_node.hpp"
#include "kitt/core/data_dir.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/config/robot_config.hpp"
#include "kitt/bus/channel_options.hpp"

namespace {
std::atomic<bool> g_stop{false};
void onSignal(int /*sig*/) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kitt-console: the live arm, contact force, obstacles, primitives, weights and "
               "learner events of a kitt bus in the browser (live, or from lcm-logplayer)"};
  kitt::console::ConsoleConfig config;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  config.lcm_url = env != nullptr ? env : "";
  std::string config_path = "robots/lwr4plus.yaml";
  std::string urdf;
  app.add_option("--lcm-url", config.lcm_url, "LCM bus (default: $LCM_DEFAULT_URL or LCM's default)");
  app.add_option("--port", config.port, "HTTP and WebSocket port")->capture_default_str();
  app.add_option("--bind", config.bind, "IPv4 address to listen on (0.0.0.0: every interface)")
      ->capture_default_str();
  std::string base;
  std::string tip;
  app.add_option("--config", config_path, "robot configuration (urdf, base_link, tip_link)")
      ->capture_default_str();
  app.add_option("--urdf", urdf, "URDF of the arm (default: the configuration's)");
  app.add_option("--base", base, "base link (default: the configuration's base_link)");
  app.add_option("--tip", tip, "tip link (default: the configuration's tip_link)");
  app.add_option("--rate", config.rate_hz, "state frames per second sent to each browser")
      ->capture_default_str();
  app.add_option("--web-dir", config.web_dir,
                 "the bundled page (default: console/ of the data directory, "
                 "kitt/core/data_dir.hpp)");
  kitt::bus::addChannelOptions(app, config.channels);
  CLI11_PARSE(app, argc, argv);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  try {
    using kitt::core::resolveDataPath;
    if (config.web_dir.empty()) config.web_dir = (kitt::core::dataDir() / "console").string();
    const kitt::config::RobotConfig rc = kitt::config::loadRobotConfig(resolveDataPath(config_path));
    urdf = urdf.empty() ? rc.urdf : resolveDataPath(urdf);
    if (base.empty()) base = rc.base_link;
    if (tip.empty()) tip = rc.tip_link;
    const kitt::core::KinematicModel model = kitt::config::loadArm(rc, urdf, base, tip);
    config.urdf_path = urdf;
    config.joint_names = model.jointNames();
    kitt::console::ConsoleNode node(config);
    std::printf("kitt-console: %s (bus %s, %s, %d joints)\n", node.url().c_str(),
                config.lcm_url.empty() ? "LCM default" : config.lcm_url.c_str(), urdf.c_str(),
                model.numJoints());
    std::fflush(stdout);
    node.run(g_stop);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
