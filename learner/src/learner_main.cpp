// kitt-learner: learns and refines the HMM primitives from DEMONSTRATION and TEACH_COMMAND,
// keeps them in --store, publishes PRIMITIVE and LEARNER_STATUS. See learner/README.md.

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>

#include <csignal>
#include <chrono>
#include <cstdio>
#include <string>

#include "kitt/bus/channel_options.hpp"
#include "kitt/bus/bus.hpp"
#include "kitt/core/check.hpp"
#include "kitt/learner/learner_node.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

// A monotonic wall clock, µs: it only paces the periodic LEARNER_STATUS (messages carry the
// robot's clock, LearnerNode::poll).
int64_t wallUtime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"kitt-learner: HMM motion primitives, batch fit and incremental refinement"};
  kitt::learner::LearnerNodeConfig config;
  std::string store = "learner-store", url, method, crash_at;
  app.add_option("--store", store, "store directory (demonstrations, models)")->capture_default_str();
  app.add_option("--period", config.sample_period,
                 "sample period of the published reference trajectories, s")->capture_default_str();
  app.add_option("--method", method, "generation method (default phase-gmr)");
  app.add_option("--eta", config.params.eta, "forgetting factor when the store has no params")
      ->capture_default_str();
  app.add_flag("--raw", config.params.raw,
               "raw refinement when the store has no params (no splice, no end anchor; SET_PARAMS "
               "raw 0/1)");
  app.add_option("--states", config.params.states, "HMM states")->capture_default_str();
  app.add_option("--mixtures", config.params.mixtures, "Gaussians per state")->capture_default_str();
  app.add_option("--lcm-url,--url", url, "LCM URL (default: LCM_DEFAULT_URL)");
  app.add_option("--crash-at", crash_at,
                 "test hook: SIGKILL itself at after-demo-stored, before-model-rename or "
                 "after-model-written");
  kitt::channels::ArmChannels arm;
  kitt::bus::addChannelOptions(app, arm);
  CLI11_PARSE(app, argc, argv);

  try {
    kitt::channels::validate(arm, "kitt-learner");
    config.status_channel = arm.status;
    config.store = store;
    if (!method.empty()) {
      const auto m = kitt::learner::methodFromName(method);
      if (!m) throw kitt::core::ConfigError("--method: '" + method + "' unknown");
      config.method = *m;
    }
    if (!crash_at.empty()) {
      config.fault = [crash_at](const std::string& point) {
        if (point == crash_at) std::raise(SIGKILL);
      };
    }
    const std::unique_ptr<lcm::LCM> bus = kitt::bus::open(url, "kitt-learner");
    lcm::LCM& lcm = *bus;
    kitt::learner::LearnerNode node(lcm, config);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::fprintf(stderr, "kitt-learner: store %s, period %g s\n", store.c_str(),
                 config.sample_period);
    while (g_stop == 0) {
      lcm.handleTimeout(20);
      node.poll(wallUtime());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-learner: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
