// kitt-logger: record an LCM bus into a log file without dropping messages (logger.hpp).

#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "logger.hpp"
#include "kitt/bus/channel_options.hpp"

namespace {
std::atomic<bool> g_stop{false};
void onSignal(int /*sig*/) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kitt-logger: record every message of an LCM bus into an LCM log file "
               "(lcm-logger's format, without its drops under load)"};
  kitt::tools::LoggerConfig config;
  const char* env = std::getenv("LCM_DEFAULT_URL");
  config.lcm_url = env != nullptr && *env != '\0' ? env : "udpm://239.255.76.67:7667?ttl=0";
  app.add_option("path", config.path, "log file (overwritten)")->required();
  app.add_option("--lcm-url", config.lcm_url, "LCM bus (default: $LCM_DEFAULT_URL, else udpm ttl=0)");
  app.add_option("--queue", config.queue_capacity, "messages LCM may queue for the writer")
      ->capture_default_str();
  std::string clock = "robot";
  app.add_option("--clock", clock,
                 "event timestamps: robot (utime of the last LWR_STATUS, 0 before it) or "
                 "receive (µs since the epoch, as lcm-logger)")
      ->check(CLI::IsMember({"robot", "receive"}))
      ->capture_default_str();
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "no summary at exit");
  kitt::channels::ArmChannels arm;
  kitt::bus::addChannelOptions(app, arm);
  CLI11_PARSE(app, argc, argv);
  config.status_channel = arm.status;
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  config.robot_clock = clock == "robot";
  try {
    kitt::tools::Logger logger(config);
    const kitt::tools::LoggerCounters c = logger.run(g_stop);
    if (!quiet || c.write_errors > 0) {
      std::fprintf(stderr, "kitt-logger: %s: %lld events, %lld bytes, %lld write errors\n",
                   config.path.c_str(), static_cast<long long>(c.events),
                   static_cast<long long>(c.bytes), static_cast<long long>(c.write_errors));
    }
    return c.write_errors > 0 ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
