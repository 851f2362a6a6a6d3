// kitt-krc-emulator: a fake KRC2lr speaking FRI 1.x to kitt-fri, with a first-order joint model
// and fault injection. For trying kitt-fri without a robot:
//   kitt-fri --bind 127.0.0.1 &  kitt-krc-emulator --remote 127.0.0.1:49938 --duration 10

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "kitt/core/check.hpp"
#include "kitt/fri/emulator.hpp"

namespace {

std::atomic<bool> g_stop{false};
void onSignal(int /*signal*/) { g_stop.store(true); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "kitt-krc-emulator: the robot side of FRI 1.x (a fake KUKA KRC2lr) for kitt-fri.\n"
      "Sends measurement datagrams every cycle, walks OFF -> MON -> CMD through kitt-fri's KRL\n"
      "handshake, computes quality from the answers, applies the commanded joint positions to a\n"
      "first-order joint model (strategy 10) or its impedance to a joint mass model (strategy 30)\n"
      "and injects faults. Prints a summary at the end; exits 1 if\n"
      "--expect-command is given and command mode was never reached or an interpolation error\n"
      "occurred."};
  std::string remote = "127.0.0.1:49938";
  std::string bind = "127.0.0.1";
  int port = 0;
  double cycle_ms = 1.0;
  double duration = 0.0;
  double restart_after = 0.0;
  std::vector<double> home = {0, 0.85, 0, -1.6, 0, 0.7, 0};
  kitt::fri::FaultConfig faults;
  bool drives_in_monitor = false;
  bool expect_command = false;
  int strategy = 10;
  app.add_option("--remote", remote, "HOST:PORT of kitt-fri")->capture_default_str();
  app.add_option("--bind", bind, "local IPv4 address of the emulated KRC")->capture_default_str();
  app.add_option("--port", port, "local UDP port (0: any)")->capture_default_str()->check(CLI::Range(0, 65535));
  app.add_option("--cycle-ms", cycle_ms, "FRI cycle in ms (friOpen argument), 1..100")
      ->capture_default_str()->check(CLI::Range(1.0, 100.0));
  app.add_option("--duration", duration, "s to run (0: until Ctrl-C)")->capture_default_str();
  app.add_option("--home", home, "initial joint positions, 7 values in rad")->expected(7);
  app.add_option("--loss", faults.loss, "probability to drop a datagram (each direction)")->capture_default_str();
  app.add_option("--delay", faults.delay, "probability to delay a datagram 1..3 cycles")->capture_default_str();
  app.add_option("--reorder", faults.reorder, "probability to swap a datagram with the next")->capture_default_str();
  app.add_option("--duplicate", faults.duplicate, "probability to send a datagram twice")->capture_default_str();
  app.add_option("--corrupt", faults.corrupt, "probability to flip 1..4 bits of a datagram")->capture_default_str();
  app.add_option("--truncate", faults.truncate, "probability to truncate a datagram")->capture_default_str();
  app.add_option("--seed", faults.seed, "seed of the fault generator")->capture_default_str();
  app.add_option("--restart-after", restart_after, "s after which the KRC restarts once (0: never)")
      ->capture_default_str();
  app.add_flag("--drives-on-in-monitor", drives_in_monitor, "drives powered in monitor mode too");
  app.add_option("--strategy", strategy, "KRL strategy at start: 10 joint position, 30 joint impedance")
      ->capture_default_str()->check(CLI::IsMember({10, 30}));
  app.add_flag("--expect-command", expect_command, "exit 1 unless command mode was reached cleanly");
  CLI11_PARSE(app, argc, argv);

  try {
    kitt::fri::EmulatorConfig config;
    config.remote = remote;
    config.bind_address = bind;
    config.bind_port = static_cast<uint16_t>(port);
    config.cycle = cycle_ms * 1e-3;
    config.faults = faults;
    config.drives_on_in_monitor = drives_in_monitor;
    config.strategy = strategy;
    kitt::fri::JointArray q0{};
    for (size_t j = 0; j < q0.size(); ++j) q0[j] = home[j];
    kitt::fri::SimplePlant plant(q0);
    kitt::fri::KrcEmulator krc(config, plant);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::fprintf(stderr, "kitt-krc-emulator: port %u -> %s, cycle %.1f ms\n", krc.localPort(),
                 remote.c_str(), cycle_ms);
    if (restart_after > 0.0 && (duration <= 0.0 || restart_after < duration)) {
      krc.run(restart_after, &g_stop);
      krc.restart(static_cast<int>(0.3 / config.cycle));
      krc.run(duration > 0.0 ? duration - restart_after : 0.0, &g_stop);
    } else {
      krc.run(duration, &g_stop);
    }
    const auto& s = krc.stats();
    std::printf(
        "state %s quality %s cycles %lld sent %lld answers %lld on_time %lld late %lld "
        "rejected %lld missed %lld command_entries %lld cycles_in_command %lld fallbacks %lld "
        "interpolation_errors %lld command_errors %lld restarts %lld strategy %d strategy_changes %lld "
        "max_step_ratio %.3f\n",
        kitt::fri::toString(krc.state()), kitt::fri::toString(krc.quality()),
        static_cast<long long>(s.cycles), static_cast<long long>(s.datagrams_sent),
        static_cast<long long>(s.answers), static_cast<long long>(s.answers_on_time),
        static_cast<long long>(s.answers_late), static_cast<long long>(s.answers_rejected),
        static_cast<long long>(s.missed), static_cast<long long>(s.command_entries),
        static_cast<long long>(s.cycles_in_command), static_cast<long long>(s.fallbacks),
        static_cast<long long>(s.interpolation_errors), static_cast<long long>(s.command_errors),
        static_cast<long long>(s.restarts), krc.strategy(),
        static_cast<long long>(s.strategy_changes), s.max_step_ratio);
    if (expect_command &&
        (s.command_entries == 0 || s.interpolation_errors > 0 || s.command_errors > 0)) {
      return 1;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
