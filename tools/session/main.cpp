// kitt-session: runs teaching scenarios end to end (sim, controller, learner, LCM logger).

#include <CLI/CLI.hpp>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <exception>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "kitt/core/data_dir.hpp"
#include "kitt/harness/bus_relay.hpp"
#include "kitt/harness/child.hpp"
#include "kitt/harness/netns.hpp"
#include "session.hpp"

namespace fs = std::filesystem;

namespace {
std::string timestamp() {
  const std::time_t now = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%d-%H%M%S", std::localtime(&now));
  return buf;
}
// A TCP port of 127.0.0.1 that is free now (the kernel's choice for port 0).
int freePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("no socket for a free port: " + std::string(std::strerror(errno)));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof addr;
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  ::close(fd);
  if (!ok) throw std::runtime_error("no free port on 127.0.0.1: " + std::string(std::strerror(errno)));
  return ntohs(addr.sin_port);
}

// kitt-console-shots beside the console: a headless browser that keeps the page open for the
// whole session and writes the screenshots when the file it waits for appears. Screenshots that
// cannot be taken (no chromium, a browser that fails) are said in one line, in the shots folder
// (not_taken.txt) and here; the session goes on.
class ConsoleShots {
 public:
  void start(const std::string& bin_dir, int port, const std::string& dir,
             const std::string& run_dir) {
    dir_ = dir;
    fs::create_directories(dir_);
    fs::remove(trigger());
    const std::string log = (fs::path(run_dir) / "kitt-console-shots.log").string();
    try {
      child_.start("kitt-console-shots",
                   {(fs::path(bin_dir) / "kitt-console-shots").string(),
                    "http://127.0.0.1:" + std::to_string(port) + "/", dir_, trigger()},
                   log);
    } catch (const std::exception& e) {
      notTaken(e.what());
      return;
    }
    // The page must be watching before the first scenario starts (the plots need the stream).
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (child_.output().find("watching") == std::string::npos) {
      if (std::chrono::steady_clock::now() > deadline || child_.waitExit(0.1)) {
        report();
        return;
      }
    }
    std::printf("kitt-session: kitt-console-shots watches the console (screenshots into %s)\n",
                dir_.c_str());
    std::fflush(stdout);
  }
  // Asks for the screenshots and waits for them (deadline), once.
  void finish() {
    if (dir_.empty() || done_) return;
    done_ = true;
    if (child_.running()) {
      std::FILE* f = std::fopen(trigger().c_str(), "w");
      if (f != nullptr) std::fclose(f);
      if (!child_.waitExit(120.0)) child_.stop();
    }
    report();
  }

 private:
  std::string trigger() const { return (fs::path(dir_) / ".session-ended").string(); }
  void report() {
    if (child_.running()) return;
    done_ = true;
    if (child_.exitedWith(0)) {
      std::printf("kitt-session: console screenshots in %s\n", dir_.c_str());
      return;
    }
    std::string why = child_.describeExit();
    std::FILE* f = std::fopen((fs::path(dir_) / "not_taken.txt").c_str(), "r");
    if (f == nullptr) {
      notTaken(why + " (log " + child_.logPath() + ")");
      return;
    }
    char line[512] = {0};
    if (std::fgets(line, sizeof line, f) != nullptr) why = line;
    std::fclose(f);
    while (!why.empty() && why.back() == '\n') why.pop_back();
    std::printf("kitt-session: console screenshots not taken: %s (log %s)\n", why.c_str(),
                child_.logPath().c_str());
  }
  // Says why in DIR/not_taken.txt (for the report) and here.
  void notTaken(const std::string& why) {
    done_ = true;
    if (std::FILE* f = std::fopen((fs::path(dir_) / "not_taken.txt").c_str(), "w")) {
      std::fprintf(f, "kitt-console-shots: %s\n", why.c_str());
      std::fclose(f);
    }
    std::printf("kitt-session: console screenshots not taken: %s\n", why.c_str());
  }
  std::string dir_;
  bool done_ = false;
  kitt::harness::Child child_;
};
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kitt-session: run teaching scenarios end to end (kitt-sim in lockstep, "
               "kitt-controller, kitt-learner, kitt-logger), one LCM log per scenario"};
  std::vector<std::string> scenarios;
  const char* env_url = std::getenv("LCM_DEFAULT_URL");
  std::string url = (env_url != nullptr && *env_url != '\0') ? env_url
                                                             : "udpm://239.255.76.67:7667?ttl=0";
  std::string run_dir;
  std::string store_dir;
  std::string bin_dir = kitt::core::executableDir().string();
  std::string data_dir;
  bool netns = false;
  bool no_logger = false;
  bool relay = false;
  int console_port = 0;
  std::string shots_dir;
  std::string robot = "sim";
  int fri_port = 49938;
  double fri_cycle = 0.004;
  std::string sensing;
  bool raw_refinement = false;
  app.add_option("scenarios", scenarios, "scenario files, run in order")->required();
  app.add_option("--lcm-url", url, "LCM bus (default: $LCM_DEFAULT_URL, else udpm ttl=0)");
  app.add_option("--run-dir", run_dir, "where logs go (default: logs/<timestamp>)");
  app.add_option("--store", store_dir, "learner store shared by the scenarios (default: RUN/store)");
  app.add_option("--bin-dir", bin_dir, "directory of the kitt executables")->capture_default_str();
  app.add_option("--data-dir", data_dir,
                 "where the scenarios' relative file arguments are (default: the data directory "
                 "beside the executables, kitt/core/data_dir.hpp)");
  app.add_flag("--netns", netns, "always run inside a private network namespace (root)");
  app.add_flag("--no-logger", no_logger, "do not record LCM logs");
  app.add_flag("--relay", relay,
               "run the bus on a lossless relay in this process (LCM tcpq on 127.0.0.1) instead "
               "of --lcm-url: every process receives every message, so the logs are complete "
               "(lcm-spy on udpm cannot watch such a session)");
  app.add_option("--console", console_port,
                 "also run kitt-console on this port of 127.0.0.1 for the whole session (on the "
                 "lossless relay, --relay, unless --netns: the page must be reachable from this "
                 "machine's browser)")
      ->check(CLI::Range(1, 65535));
  app.add_option("--console-shots", shots_dir,
                 "a headless browser watches kitt-console for the whole session and writes "
                 "screenshots of its views into this folder (kitt-console-shots); without "
                 "--console the console runs on the session's bus, on a free port");
  app.add_option("--robot", robot,
                 "sim: kitt-sim in gated lockstep (reproducible); fri-sim: kitt-fri with "
                 "kitt-sim --fri as the KRC and arm, at the robot's pace; attach: a kitt-fri "
                 "already on the bus (the real robot). Without the lockstep sim there is no "
                 "SIM_WORLD: scenarios waiting on human_idle or human_inactive are refused")
      ->check(CLI::IsMember({"sim", "fri-sim", "attach"}))
      ->capture_default_str();
  app.add_option("--fri-port", fri_port, "fri-sim: kitt-fri's UDP port on 127.0.0.1")
      ->check(CLI::Range(1, 65535))
      ->capture_default_str();
  app.add_option("--fri-cycle", fri_cycle,
                 "fri-sim: the FRI cycle of kitt-sim --fri, s (4 ms: without SCHED_FIFO a loaded "
                 "machine misses 1 ms answers and the KRC falls back to monitor mode)")
      ->check(CLI::Range(0.001, 0.1))
      ->capture_default_str();
  app.add_option("--sensing", sensing,
                 "ideal or realistic sensing and hand in kitt-sim for every scenario, replacing "
                 "their sensing blocks (sim/README.md)")
      ->check(CLI::IsMember({"ideal", "realistic"}));
  app.add_flag("--raw-refinement", raw_refinement,
               "kitt-learner --raw: the HMM's own refinement, no reference splice and no end "
               "anchor, for a store without parameters yet (learner/README.md)");
  CLI11_PARSE(app, argc, argv);

  if (console_port > 0 && !netns) relay = true;

  try {
    const std::vector<std::string> self(argv, argv + argc);
    std::unique_ptr<kitt::harness::BusRelay> bus_relay;
    if (relay) {
      if (netns && !kitt::harness::inPrivateNetns()) {
        const std::string why = kitt::harness::reexecInPrivateNetns(self);
        std::fprintf(stderr, "kitt-session: %s\n", why.c_str());
        return 2;
      }
      bus_relay = std::make_unique<kitt::harness::BusRelay>();
      url = bus_relay->url();
      std::printf("kitt-session: the bus is the lossless relay %s (lcm-spy -l %s)\n", url.c_str(),
                  url.c_str());
    } else if (url.rfind("udpm://", 0) != 0) {
      std::fprintf(stderr, "kitt-session: the processes need a shared bus; '%s' is not udpm://\n",
                   url.c_str());
      return 2;
    } else if (!kitt::harness::inPrivateNetns()) {
      if (netns || !kitt::harness::multicastWorks(url, 500)) {
        if (!netns) std::printf("kitt-session: multicast does not work here; using a private network namespace\n");
        const std::string why = kitt::harness::reexecInPrivateNetns(self);
        std::fprintf(stderr, "kitt-session: %s\n%s\n", why.c_str(),
                     kitt::harness::multicastHelp("kitt-session").c_str());
        return 2;
      }
    } else if (!kitt::harness::multicastWorks(url, 1000)) {
      std::fprintf(stderr, "kitt-session: multicast fails even in the private namespace\n");
      return 2;
    }

    std::vector<kitt::tools::ScenarioSpec> specs;
    for (const std::string& s : scenarios) specs.push_back(kitt::tools::loadScenario(s));
    const kitt::tools::SessionRobot robot_kind =
        robot == "fri-sim"  ? kitt::tools::SessionRobot::kFriSim
        : robot == "attach" ? kitt::tools::SessionRobot::kAttach
                            : kitt::tools::SessionRobot::kSim;
    // Refused before anything starts (runScenario checks again for its other callers).
    for (const kitt::tools::ScenarioSpec& spec : specs) {
      const std::string why = kitt::tools::robotRefusal(spec, robot_kind);
      if (!why.empty()) {
        std::fprintf(stderr, "kitt-session: %s\n", why.c_str());
        return 2;
      }
    }
    if (data_dir.empty()) data_dir = kitt::core::dataDir().string();
    if (run_dir.empty()) run_dir = (fs::path("logs") / timestamp()).string();
    if (store_dir.empty()) store_dir = (fs::path(run_dir) / "store").string();
    kitt::tools::SessionOptions options{data_dir, bin_dir, run_dir, store_dir, url, !no_logger};
    options.relay = bus_relay.get();
    options.robot = robot_kind;
    options.fri_port = fri_port;
    options.fri_cycle = fri_cycle;
    options.sensing = sensing;
    options.raw_refinement = raw_refinement;
    kitt::harness::Child console;
    if (console_port == 0 && !shots_dir.empty()) console_port = freePort();
    if (console_port > 0) {
      fs::create_directories(run_dir);
      const std::string log = (fs::path(run_dir) / "kitt-console.log").string();
      console.start("kitt-console",
                    {(fs::path(bin_dir) / "kitt-console").string(), "--lcm-url", url, "--port",
                     std::to_string(console_port)},
                    log);
      // A console that cannot start (port in use) ends at once: say so instead of running
      // the session without it.
      if (console.waitExit(1.0)) {
        throw std::runtime_error("kitt-console ended (" + console.describeExit() + "):\n" +
                                 kitt::harness::ProcessGroup::tail(log, 5));
      }
      if (bus_relay != nullptr) {
        // The console watches the whole session on the relay: each scenario's recording ends
        // when only it and this process are connected, so it must be connected before them.
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        while (bus_relay->clients() < 1) {
          if (std::chrono::steady_clock::now() > deadline || console.waitExit(0.05)) {
            throw std::runtime_error("kitt-console did not connect to the session's bus " + url +
                                     ":\n" + kitt::harness::ProcessGroup::tail(log, 5));
          }
        }
        options.relay_watchers = 1;
      }
      std::printf("kitt-session: kitt-console at http://127.0.0.1:%d/ (log %s)\n", console_port,
                  log.c_str());
      std::fflush(stdout);
    }
    ConsoleShots shots;
    if (!shots_dir.empty()) {
      shots.start(bin_dir, console_port, shots_dir, run_dir);
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& spec : specs) {
      std::printf("[%s] %s\n", spec.name.c_str(), spec.description.c_str());
      std::fflush(stdout);
      const kitt::tools::ScenarioResult r = kitt::tools::runScenario(spec, options);
      if (!r.ok) {
        shots.finish();
        std::fprintf(stderr, "kitt-session: scenario '%s' failed: %s\n", spec.name.c_str(),
                     r.error.c_str());
        std::fprintf(stderr, "kitt-session: logs so far in %s\n", run_dir.c_str());
        return 1;
      }
      std::printf("[%s] done: %.1f s wall, %.1f s simulated, log %s\n", spec.name.c_str(),
                  r.wall_s, r.sim_s, r.log_path.c_str());
      std::fflush(stdout);
    }
    shots.finish();
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("kitt-session: %zu scenario(s) in %.1f s; logs in %s\n", specs.size(), total,
                run_dir.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-session: %s\n", e.what());
    return 1;
  }
  return 0;
}
