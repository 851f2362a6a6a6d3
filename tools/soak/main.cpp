// kitt-soak: the real-time loop soak (driver.hpp) and its passive probe (probe.hpp).

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "driver.hpp"
#include "kitt/core/data_dir.hpp"
#include "kitt/harness/netns.hpp"
#include "probe.hpp"

namespace fs = std::filesystem;

namespace {
std::string selfExe() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("kitt-soak") : exe.string();
}

std::string timestamp() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", std::localtime(&now));
  return buf;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kitt-soak: real-time loop soak. kitt-sim paced at 1 kHz by the wall clock, "
               "kitt-controller, kitt-learner (refining 'ee' every few seconds) and kitt-logger as "
               "separate processes over UDP multicast in a private network namespace; a passive "
               "probe measures status->command latency, late and missing commands, controller "
               "overruns; RSS of every process sampled each second. Writes one JSON result."};
  kitt::soak::SoakOptions o;
  const char* env_url = std::getenv("LCM_DEFAULT_URL");
  o.lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  if (env_url != nullptr && std::string(env_url).rfind("udpm://", 0) == 0) o.lcm_url = env_url;
  o.self_exe = selfExe();
  o.bin_dir = fs::path(o.self_exe).parent_path().string();
  bool long_run = false;
  bool probe = false;
  app.add_option("--duration", o.duration_s, "measurement window, s")->capture_default_str();
  app.add_flag("--long", long_run, "the long soak: a 60 s window (overrides --duration)");
  app.add_option("--refine-period", o.refine_period_s,
                 "period of the injected refinement demonstrations, s (0: none)")
      ->capture_default_str();
  app.add_flag("--no-execute", [&](std::int64_t) { o.execute = false; },
               "no EXECUTE/HOME cycle (the controller holds)");
  app.add_option("--rt", o.rt_priority,
                 "run kitt-sim and kitt-controller under SCHED_FIFO at this priority (root; "
                 "0: default scheduler)")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  app.add_option("--out", o.out_path, "JSON result (default: RUN_DIR/soak.json)");
  app.add_option("--run-dir", o.run_dir, "process logs, LCM log, learner store "
                                         "(default: logs/soak-<time>)");
  app.add_option("--bin-dir", o.bin_dir, "directory of the kitt executables")
      ->capture_default_str();
  app.add_option("--data-dir", o.data_dir,
                 "where scenarios/ is (default: the data directory, kitt/core/data_dir.hpp)");
  app.add_option("--lcm-url", o.lcm_url, "udpm:// bus")->capture_default_str();
  app.add_option("--name", o.name, "suite name in the result")->capture_default_str();
  app.add_flag("--probe", probe, "run as the passive probe (started by the soak itself)");
  int64_t window_start_us = 0;
  app.add_option("--window-start", window_start_us,
                 "probes: start of the window, CLOCK_REALTIME us (0: at once)");
  bool timer_probe = false;
  app.add_flag("--timer-probe", timer_probe,
               "run as the platform's timer-latency probe (started by the soak itself)");
  CLI11_PARSE(app, argc, argv);
  if (long_run) o.duration_s = 60.0;

  try {
    if (probe) {
      kitt::soak::ProbeOptions p{o.lcm_url, o.duration_s, o.out_path, window_start_us};
      kitt::soak::runProbe(p);
      return 0;
    }
    if (timer_probe) {
      kitt::soak::ProbeOptions p{o.lcm_url, o.duration_s, o.out_path, window_start_us};
      kitt::soak::runTimerProbe(p);
      return 0;
    }
    if (o.lcm_url.rfind("udpm://", 0) != 0) {
      std::fprintf(stderr, "kitt-soak: the processes need a shared udpm:// bus, not '%s'\n",
                   o.lcm_url.c_str());
      return 2;
    }
    if (!kitt::harness::inPrivateNetns()) {
      if (::geteuid() == 0) {
        const std::vector<std::string> self(argv, argv + argc);
        const std::string why = kitt::harness::reexecInPrivateNetns(self);
        std::fprintf(stderr, "kitt-soak: %s\n", why.c_str());
        return 2;
      }
      if (!kitt::harness::multicastWorks(o.lcm_url, 500)) {
        std::fprintf(stderr, "kitt-soak: not root (no private network namespace) and %s\n",
                     kitt::harness::multicastHelp("kitt-soak").c_str());
        return 2;
      }
      std::fprintf(stderr, "kitt-soak: not root: running on the host's loopback multicast\n");
    } else if (!kitt::harness::multicastWorks(o.lcm_url, 1000)) {
      std::fprintf(stderr, "kitt-soak: multicast fails even in the private namespace\n");
      return 2;
    }
    if (o.data_dir.empty()) o.data_dir = kitt::core::dataDir().string();
    if (o.run_dir.empty()) o.run_dir = (fs::path("logs") / ("soak-" + timestamp())).string();
    if (o.out_path.empty()) o.out_path = (fs::path(o.run_dir) / "soak.json").string();
    std::printf("kitt-soak: %.0f s window; processes, logs and store in %s\n", o.duration_s,
                o.run_dir.c_str());
    std::fflush(stdout);
    const nlohmann::json r = kitt::soak::runSoak(o);
    std::printf("%s", kitt::soak::summary(r).c_str());
    std::printf("kitt-soak: result in %s\n", o.out_path.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-soak: %s\n", e.what());
    return 1;
  }
  return 0;
}
