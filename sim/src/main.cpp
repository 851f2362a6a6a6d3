// kitt-sim: the simulated LWR 4+ and its driver on LCM (see sim/README.md).

#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <thread>

#include <lcm/lcm-cpp.hpp>

#include "kitt/bus/bus.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/sim/fri_sim_node.hpp"
#include "kitt/core/data_dir.hpp"
#include "kitt/config/robot_config.hpp"
#include "kitt/sim/scenario.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/bus/channel_options.hpp"

namespace {

std::atomic<bool> g_stop{false};
std::atomic<kitt::sim::FriSimNode*> g_fri_node{nullptr};

void onSignal(int /*sig*/) { g_stop.store(true); }
// --fri: SIGUSR1 starts a fault burst (requestBurst is a lock-free atomic store).
void onBurstSignal(int /*sig*/) {
  kitt::sim::FriSimNode* node = g_fri_node.load();
  if (node != nullptr) node->requestBurst();
}

}  // namespace

int main(int argc, char** argv) {
  using kitt::sim::ControlMode;
  CLI::App app{
      "kitt-sim: ODE simulation of a 7-joint arm (default KUKA LWR 4+) speaking the driver's LCM "
      "channels: publishes LWR_STATUS (1 kHz simulated), LWR_FRI_STATE (100 Hz), SIM_WORLD "
      "(10 Hz); subscribes LWR_COMMAND and SIM_PUSH."};
  std::string lcm_url;
  std::string config_path = "robots/lwr4plus.yaml";
  std::string urdf;
  std::string base;
  std::string tip;
  std::string scenario_path;
  std::string mode = "position";
  std::string engine = "reduced";
  kitt::sim::SimParams params;
  kitt::sim::SimNodeConfig node_cfg;
  app.add_option("--lcm-url", lcm_url, "LCM URL (default: $LCM_DEFAULT_URL or LCM's default)");
  app.add_option("--config", config_path,
                 "robot configuration (urdf, base_link, tip_link, home pose)")
      ->capture_default_str();
  app.add_option("--urdf", urdf, "URDF of the arm (default: the config's, robots/lwr4plus.urdf)");
  app.add_option("--base", base, "base link (default: the config's base_link)");
  app.add_option("--tip", tip, "tip link (default: the config's tip_link)");
  app.add_option("--scenario", scenario_path, "scenario YAML: obstacles and the simulated human");
  std::string sensing;
  app.add_option("--sensing", sensing,
                 "ideal or realistic: replaces the scenario's sensing block (sim/README.md)")
      ->check(CLI::IsMember({"ideal", "realistic"}));
  app.add_option("--rate", node_cfg.rate,
                 "simulated seconds per wall second (1 = real time, 0 = as fast as possible)")
      ->capture_default_str();
  app.add_flag("--lockstep", node_cfg.lockstep,
               "step only when the command echoing the last status utime arrives");
  app.add_flag("--gate", node_cfg.gate,
               "with --lockstep: also step only while SIM_GATE allows it (a session driver "
               "keeps the sim's time where it acts; see sim_gate_t.lcm)");
  app.add_option("--lockstep-timeout", node_cfg.lockstep_timeout,
                 "lockstep: wall-clock wait for the answer before counting a miss, s")
      ->capture_default_str();
  app.add_option("--duration", node_cfg.duration,
                 "simulated seconds to run, then exit 0 (0 = until SIGINT/SIGTERM)")
      ->capture_default_str();
  app.add_option("--mode", mode, "control mode: position (FRI joint position) or torque "
                                 "(joint impedance, zero stiffness: torque + gravity comp.)")
      ->check(CLI::IsMember({"position", "torque"}))
      ->capture_default_str();
  app.add_option("--engine", engine, "arm physics: reduced (kitt's joint-space dynamics) or ode "
                                     "(ODE's dWorldStep, the reference; sim/README.md)")
      ->check(CLI::IsMember({"reduced", "ode"}))
      ->capture_default_str();
  app.add_option("--start-guard", params.start_guard,
                 "commands are ignored for this long after start (simulated s)")
      ->capture_default_str();
  app.add_option("--stale-timeout", params.stale_timeout,
                 "hold position when no valid command came for this long (simulated s)")
      ->capture_default_str();
  app.add_option("--observer-gain", params.observer_gain,
                 "momentum observer gain K_O (1/s) for joint_torque_external")
      ->capture_default_str();
  app.add_option("--torque-damping", params.torque_mode_damping,
                 "viscous joint damping in torque mode (Nm s/rad)")
      ->capture_default_str();
  std::string fri_remote;
  double fri_cycle = 0.001;
  std::string fri_bind = "0.0.0.0";
  app.add_option("--fri", fri_remote,
                 "play the KUKA robot side of FRI 1.x over UDP toward a kitt-fri driver at "
                 "HOST:PORT (IPv4); kitt-fri then publishes LWR_STATUS and takes LWR_COMMAND, "
                 "kitt-sim only takes SIM_PUSH; --lockstep waits for each answer "
                 "(--lockstep-timeout), otherwise paced by the wall clock at --fri-cycle");
  app.add_option("--fri-cycle", fri_cycle, "--fri: FRI cycle, s (0.001..0.1)")
      ->capture_default_str();
  app.add_option("--fri-bind", fri_bind, "--fri: local IPv4 address of the KRC's UDP socket")
      ->capture_default_str();
  kitt::sim::FriSimConfig fri_cfg;
  app.add_option("--fri-burst-loss", fri_cfg.burst.loss,
                 "--fri: during a fault burst, the probability of losing each measurement "
                 "datagram and, independently, each answer (0..1; 0.4 for 0.4 s drops the KRC "
                 "to monitor mode)")
      ->capture_default_str();
  app.add_option("--fri-burst-for", fri_cfg.burst_duration,
                 "--fri: robot seconds a fault burst lasts")
      ->capture_default_str();
  app.add_option("--fri-burst-at", fri_cfg.burst_at,
                 "--fri: robot time of a fault burst, s (-1: none; SIGUSR1 starts one at any "
                 "time)")
      ->capture_default_str();
  kitt::bus::addChannelOptions(app, node_cfg.channels);
  CLI11_PARSE(app, argc, argv);

  try {
    using kitt::core::resolveDataPath;
    const kitt::config::RobotConfig rc = kitt::config::loadRobotConfig(resolveDataPath(config_path));
    const std::string urdf_path = urdf.empty() ? rc.urdf : resolveDataPath(urdf);
    // The robot configuration's tool joined at the tip (kitt/config/robot_config.hpp).
    const kitt::core::KinematicModel model =
        kitt::config::loadArm(rc, urdf.empty() ? "" : urdf_path, base, tip);
    if (static_cast<int>(rc.home.size()) != model.numJoints()) {
      throw kitt::core::ConfigError(
          config_path + ": home has " + std::to_string(rc.home.size()) +
          " angles but the chain of " + urdf_path + " has " +
          std::to_string(model.numJoints()) + " joints (pass --config for this robot)");
    }
    kitt::core::JointVector q0(model.numJoints());
    for (int j = 0; j < model.numJoints(); ++j) q0(j) = rc.home[static_cast<size_t>(j)];
    kitt::sim::Scenario scenario;
    if (!scenario_path.empty()) {
      scenario = kitt::sim::loadScenario(resolveDataPath(scenario_path), model);
    }
    if (!sensing.empty()) scenario.sensing = kitt::sim::sensingPreset(sensing, "--sensing");
    params.mode = mode == "torque" ? ControlMode::kTorque : ControlMode::kPosition;
    params.engine = engine == "ode" ? kitt::sim::Engine::kOde : kitt::sim::Engine::kReduced;
    if (!fri_remote.empty()) {
      if (node_cfg.gate) {
        throw kitt::core::ConfigError("--gate with --fri: the gate paces the LCM lockstep only "
                                      "(kitt-fri answers the FRI cycle)");
      }
      if (params.mode != ControlMode::kPosition) {
        throw kitt::core::ConfigError("--mode " + mode + " with --fri: FRI plays joint "
                                      "position control, use --mode position");
      }
    }
    kitt::sim::Simulator sim(model, q0, params, scenario);

    const std::unique_ptr<lcm::LCM> bus = kitt::bus::open(lcm_url, "kitt-sim");
    lcm::LCM& lcm = *bus;
    struct sigaction sa {};
    sa.sa_handler = &onSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    if (!fri_remote.empty()) {
      std::fprintf(stderr, "kitt-sim: %s (%d joints), FRI robot side toward %s, cycle %.3f s, %s, "
                   "scenario %s\n",
                   urdf_path.c_str(), model.numJoints(), fri_remote.c_str(), fri_cycle,
                   node_cfg.lockstep ? "lockstep" : "paced to wall clock",
                   scenario_path.empty() ? "(none)" : scenario_path.c_str());
      fri_cfg.remote = fri_remote;
      fri_cfg.bind_address = fri_bind;
      fri_cfg.cycle = fri_cycle;
      fri_cfg.lockstep = node_cfg.lockstep;
      fri_cfg.lockstep_timeout = node_cfg.lockstep_timeout;
      fri_cfg.duration = node_cfg.duration;
      kitt::sim::FriSimNode fri_node(lcm, sim, fri_cfg);
      g_fri_node.store(&fri_node);
      struct sigaction usr {};
      usr.sa_handler = &onBurstSignal;
      sigemptyset(&usr.sa_mask);
      sigaction(SIGUSR1, &usr, nullptr);
      fri_node.run(g_stop);
      signal(SIGUSR1, SIG_IGN);
      g_fri_node.store(nullptr);
      if (!sim.output().healthy) {
        std::fprintf(stderr, "kitt-sim: the simulation became non-finite and was frozen\n");
        return 2;
      }
      return 0;
    }
    kitt::sim::SimNode node(lcm, sim, node_cfg);

    std::fprintf(stderr,
                 "kitt-sim: %s (%d joints, %s to %s), mode %s, engine %s, %s, scenario %s, "
                 "sensing %s\n",
                 urdf_path.c_str(), model.numJoints(), model.baseLinkName().c_str(),
                 model.tipLinkName().c_str(), kitt::sim::toString(params.mode),
                 kitt::sim::toString(params.engine),
                 node_cfg.lockstep ? "lockstep"
                                   : (node_cfg.rate > 0 ? "paced to wall clock" : "unpaced"),
                 scenario_path.empty() ? "(none)" : scenario_path.c_str(),
                 scenario.sensing.describe().c_str());
    const auto wall0 = std::chrono::steady_clock::now();
    node.run(g_stop);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0)
                            .count();
    const double simulated = static_cast<double>(sim.utime()) * 1e-6;
    const kitt::sim::SafetyCounters& c = sim.output().counters;
    std::fprintf(stderr,
                 "kitt-sim: %.3f s simulated in %.3f s wall (x%.1f); commands accepted %lld, "
                 "rejected %lld, stale %lld, guarded %lld, clamped %lld; hold events %lld; "
                 "lockstep misses %lld; pushes received %lld, rejected %lld\n",
                 simulated, wall, wall > 0 ? simulated / wall : 0.0,
                 static_cast<long long>(c.accepted), static_cast<long long>(c.rejected),
                 static_cast<long long>(c.stale), static_cast<long long>(c.guarded),
                 static_cast<long long>(c.clamped), static_cast<long long>(c.hold_events),
                 static_cast<long long>(c.misses),
                 static_cast<long long>(node.stats().pushes_received),
                 static_cast<long long>(c.pushes_rejected));
    if (!sim.output().healthy) {
      std::fprintf(stderr, "kitt-sim: the simulation became non-finite and was frozen\n");
      return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-sim: %s\n", e.what());
    return 1;
  }
  return 0;
}
