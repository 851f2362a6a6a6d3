// kitt-fri: the KUKA LWR 4+ driver over FRI 1.x. Publishes LWR_STATUS and LWR_FRI_STATE and
// follows LWR_COMMAND, exactly like kitt-sim. Read drivers/fri/README.md (robot safety) before
// running it on a robot.

#include <sched.h>
#include <sys/mman.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "kitt/bus/bus.hpp"
#include "kitt/config/robot_config.hpp"
#include "kitt/core/check.hpp"
#include "kitt/core/data_dir.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/fri/fri_node.hpp"
#include "kitt/bus/channel_options.hpp"

namespace {

std::atomic<bool> g_stop{false};

void onSignal(int /*signal*/) { g_stop.store(true); }

kitt::fri::Quality parseQuality(const std::string& text) {
  if (text == "BAD") return kitt::fri::Quality::kBad;
  if (text == "OK") return kitt::fri::Quality::kOk;
  if (text == "PERFECT") return kitt::fri::Quality::kPerfect;
  throw kitt::core::ConfigError("kitt-fri: --min-quality '" + text +
                                "' is invalid: expected BAD, OK or PERFECT");
}

void setupRealtime(int priority) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    throw kitt::core::ConfigError(std::string("kitt-fri: --realtime: mlockall failed: ") +
                                  std::strerror(errno));
  }
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
    throw kitt::core::ConfigError("kitt-fri: --realtime: SCHED_FIFO priority " +
                                  std::to_string(priority) + " refused: " + std::strerror(errno) +
                                  " (run as root or grant CAP_SYS_NICE, or drop --realtime)");
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "kitt-fri: KUKA LWR 4+ driver over the Fast Research Interface 1.x (KRC2lr).\n"
      "Answers every FRI measurement datagram at once, publishes LWR_STATUS (every datagram)\n"
      "and LWR_FRI_STATE (decimated), follows LWR_COMMAND (joint positions) in command mode,\n"
      "and in joint impedance (--strategy 30) LWR_IMPEDANCE_COMMAND (stiffness, damping, torque).\n"
      "Holds the KRC's set-point outside command mode, before the drives are on, without a\n"
      "fresh command and after an external-torque trip. See drivers/fri/README.md."};
  std::string bind = "0.0.0.0";
  int port = kitt::fri::kDefaultPort;
  std::string lcm_url;
  std::string config_path = "robots/lwr4plus.yaml";
  std::string urdf;
  std::string base;
  std::string tip;
  double limit_margin_deg = 1.0;
  double velocity_scale = 0.5;
  double start_guard = 0.5;
  double command_timeout = 0.02;
  double engage_tolerance = 0.05;
  double ext_torque_fraction = 0.4;
  double ext_torque_sign = 1.0;
  double trip_release = 1.0;
  std::string min_quality = "PERFECT";
  double quality_settle = 0.2;
  bool monitor_only = false;
  double fri_state_rate = 50.0;
  bool realtime = false;
  int strategy = 10;
  double torque_fraction = 0.1;
  kitt::fri::ImpedanceParams imp;
  int priority = 80;
  app.add_option("--port", port, "UDP port the KRC sends to (FRISOCK in dlrrc.ini)")
      ->capture_default_str()->check(CLI::Range(1, 65535));
  app.add_option("--bind", bind, "local IPv4 address to bind (the FRI network card)")
      ->capture_default_str();
  app.add_option("--lcm-url", lcm_url, "LCM URL (default: $LCM_DEFAULT_URL or LCM's default)");
  app.add_option("--config", config_path,
                 "robot configuration: the URDF (joint position and velocity limits) and chain")
      ->capture_default_str();
  app.add_option("--urdf", urdf, "robot description (default: the configuration's)");
  app.add_option("--base", base, "base link of the chain (default: the configuration's)");
  app.add_option("--tip", tip, "tip link of the chain (default: the configuration's)");
  app.add_option("--limit-margin", limit_margin_deg, "deg kept away from each joint limit")
      ->capture_default_str();
  app.add_option("--velocity-scale", velocity_scale,
                 "per-cycle step = scale * URDF velocity limit * cycle, (0, 1]")
      ->capture_default_str();
  app.add_option("--start-guard", start_guard, "s: commands ignored after the first status")
      ->capture_default_str();
  app.add_option("--command-timeout", command_timeout,
                 "s: a command older than max(this, 2 cycles) makes the driver hold")
      ->capture_default_str();
  app.add_option("--engage-tolerance", engage_tolerance,
                 "rad: after holding, follow only commands this close to the held position")
      ->capture_default_str();
  app.add_option("--ext-torque-fraction", ext_torque_fraction,
                 "external-torque trip level as a fraction of the URDF effort limits, (0, 1]")
      ->capture_default_str();
  app.add_option("--ext-torque-sign", ext_torque_sign,
                 "+1 or -1: maps estExtJntTrq to tau_ext = J^T f (f applied to the robot)")
      ->capture_default_str();
  app.add_option("--trip-release", trip_release,
                 "s below half the trip level before a trip releases (0: latched)")
      ->capture_default_str();
  app.add_option("--min-quality", min_quality, "quality needed to request friStart: BAD, OK, PERFECT")
      ->capture_default_str();
  app.add_option("--quality-settle", quality_settle, "s at that quality before requesting friStart")
      ->capture_default_str();
  app.add_flag("--monitor-only", monitor_only, "never request command mode (publish only)");
  app.add_option("--fri-state-rate", fri_state_rate, "Hz of LWR_FRI_STATE")->capture_default_str();
  app.add_option("--strategy", strategy,
                 "KRL strategy to ask for at start: 10 joint position, 30 joint impedance "
                 "(stiffness, damping and torque from LWR_IMPEDANCE_COMMAND)")
      ->capture_default_str()->check(CLI::IsMember({10, 30}));
  app.add_option("--max-stiffness", imp.max_stiffness, "Nm/rad, limit of the commanded joint stiffness")
      ->capture_default_str();
  app.add_option("--max-stiffness-rate", imp.max_stiffness_rate, "Nm/rad per s, its change limit")
      ->capture_default_str();
  app.add_option("--max-damping-rate", imp.max_damping_rate, "1/s, change limit of the normalised damping")
      ->capture_default_str();
  app.add_option("--torque-fraction", torque_fraction,
                 "limit of the added joint torque, fraction of the URDF effort limits")
      ->capture_default_str();
  app.add_option("--max-torque-rate", imp.max_torque_rate, "Nm/s, change limit of the added torque")
      ->capture_default_str();
  app.add_option("--hold-stiffness", imp.hold_stiffness,
                 "Nm/rad without a fresh impedance command and while holding (>= 100)")
      ->capture_default_str();
  app.add_option("--hold-damping", imp.hold_damping, "normalised damping of the hold")
      ->capture_default_str();
  app.add_flag("--realtime", realtime, "mlockall and SCHED_FIFO (refuses to start if denied)");
  app.add_option("--priority", priority, "SCHED_FIFO priority with --realtime (capped at 90)")
      ->capture_default_str()->check(CLI::Range(1, 90));
  kitt::channels::ArmChannels arm;
  kitt::bus::addChannelOptions(app, arm);
  std::string sign_check;
  kitt::fri::SignCheckParams sign_params;
  app.add_option("--sign-check", sign_check,
                 "before the first command mode, wait for a push of the flange in this direction "
                 "(up, down, +x, -x, +y, -y; base frame) and refuse to engage if the external "
                 "torque has the wrong sign (docs/real-robot.md, step 5)");
  app.add_option("--sign-check-force", sign_params.force, "N the push must reach along it")
      ->capture_default_str();
  app.add_option("--sign-check-hold", sign_params.hold, "s the push must last")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    using kitt::core::resolveDataPath;
    const kitt::config::RobotConfig rc = kitt::config::loadRobotConfig(resolveDataPath(config_path));
    urdf = urdf.empty() ? rc.urdf : resolveDataPath(urdf);
    if (base.empty()) base = rc.base_link;
    if (tip.empty()) tip = rc.tip_link;
    const auto model = kitt::config::loadArm(rc, urdf, base, tip);
    // The robot configuration's limits, unless given on the command line.
    auto cell = [&](const char* option, const std::optional<double>& limit, double& value) {
      if (limit && app.count(option) == 0) value = *limit;
    };
    cell("--velocity-scale", rc.limits.velocity_scale, velocity_scale);
    cell("--limit-margin", rc.limits.limit_margin_deg, limit_margin_deg);
    cell("--ext-torque-fraction", rc.limits.ext_torque_fraction, ext_torque_fraction);
    cell("--torque-fraction", rc.limits.torque_fraction, torque_fraction);
    cell("--max-stiffness", rc.limits.max_stiffness, imp.max_stiffness);
    kitt::fri::DriverParams params =
        kitt::fri::DriverParams::fromModel(model, ext_torque_fraction, torque_fraction);
    imp.max_torque = params.impedance.max_torque;
    params.impedance = imp;
    params.strategy = strategy;
    params.limit_margin = limit_margin_deg * M_PI / 180.0;
    params.velocity_scale = velocity_scale;
    params.start_guard = start_guard;
    params.command_timeout = command_timeout;
    params.engage_tolerance = engage_tolerance;
    params.ext_torque_sign = ext_torque_sign;
    params.trip_release = trip_release;
    params.min_start_quality = parseQuality(min_quality);
    params.quality_settle = quality_settle;
    params.auto_command = !monitor_only;
    params.validate();

    kitt::fri::NodeConfig config;
    config.bind_address = bind;
    config.port = static_cast<uint16_t>(port);
    config.fri_state_rate = fri_state_rate;
    config.channels = arm;
    if (!sign_check.empty()) {
      sign_params.enabled = true;
      sign_params.direction_W = kitt::fri::SignCheckParams::directionFromName(sign_check);
    }
    config.sign_check = sign_params;
    config.model = &model;

    const std::unique_ptr<lcm::LCM> bus = kitt::bus::open(lcm_url, "kitt-fri");
    lcm::LCM& lcm = *bus;
    kitt::fri::FriNode node(lcm, params, config);
    if (realtime) setupRealtime(priority);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::fprintf(stderr, "kitt-fri: listening on %s:%u, limits from %s\n", bind.c_str(),
                 node.port(), urdf.c_str());
    if (sign_params.enabled) {
      std::fprintf(stderr,
                   "kitt-fri: sign check: push the flange %s with at least %.0f N for %.1f s "
                   "(monitor mode); command mode only after that\n",
                   sign_check.c_str(), sign_params.force, sign_params.hold);
    }
    node.run(g_stop);
    if (sign_params.enabled) {
      const auto status = node.signCheck().status;
      std::fprintf(stderr, "kitt-fri: sign check: %s%s\n", kitt::fri::toString(status),
                   status == kitt::fri::SignCheckStatus::kWrongSign
                       ? (ext_torque_sign > 0 ? ": restart with --ext-torque-sign -1"
                                              : ": restart with --ext-torque-sign 1")
                       : "");
    }
    const auto& c = node.state().counters;
    std::fprintf(stderr,
                 "kitt-fri: stopped. datagrams %lld (rejected %lld, lost %lld), answers %lld, "
                 "commands %lld (accepted %lld, rejected %lld, stale %lld, guarded %lld), "
                 "torque trips %lld\n",
                 static_cast<long long>(c.datagrams_received),
                 static_cast<long long>(c.datagrams_rejected),
                 static_cast<long long>(c.datagrams_lost), static_cast<long long>(c.answers_sent),
                 static_cast<long long>(c.commands_received),
                 static_cast<long long>(c.commands_accepted),
                 static_cast<long long>(c.commands_rejected),
                 static_cast<long long>(c.commands_stale),
                 static_cast<long long>(c.commands_guarded),
                 static_cast<long long>(c.ext_torque_trips));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
