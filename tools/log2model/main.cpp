// kitt-log2model: re-runs the learner over session logs (their DEMONSTRATION and TEACH_COMMAND
// events, in order, through the learner's own node) and leaves the resulting models in a store
// directory. See tools/log2model/README.md.

#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "kitt/core/check.hpp"
#include "kitt/learner/learner_node.hpp"
#include "log_replay.hpp"

int main(int argc, char** argv) {
  CLI::App app{"kitt-log2model: learn the models of session logs again, into a store directory"};
  kitt::learner::LearnerNodeConfig config;
  std::vector<std::string> logs;
  std::string store, method;
  bool check = false;
  double timeout = 300.0;
  app.add_option("logs", logs, "session logs (.lcmlog), replayed in this order, one learner "
                               "start each")->required()->check(CLI::ExistingFile);
  app.add_option("--store", store, "store directory (created; models in models/<primitive>/)")
      ->required();
  app.add_option("--period", config.sample_period,
                 "sample period of the reference trajectories, s")->capture_default_str();
  app.add_option("--method", method, "generation method (default phase-gmr)");
  app.add_option("--eta", config.params.eta, "forgetting factor when the store has no params")
      ->capture_default_str();
  app.add_option("--states", config.params.states, "HMM states")->capture_default_str();
  app.add_option("--mixtures", config.params.mixtures, "Gaussians per state")
      ->capture_default_str();
  app.add_flag("--check", check,
               "compare the versions made with the PRIMITIVE messages of the logs (every field "
               "but utime, doubles to 1e-9 relative); exit 2 on a difference");
  app.add_option("--timeout", timeout, "longest wait for the learner after a log's last event, s")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    config.store = store;
    if (!method.empty()) {
      const auto m = kitt::learner::methodFromName(method);
      if (!m) throw kitt::core::ConfigError("--method: '" + method + "' unknown");
      config.method = *m;
    }
    int mismatches = 0;
    for (const std::string& log : logs) {
      const kitt::tools::LearnerReplayResult r =
          kitt::tools::replayIntoLearner(log, config, timeout);
      std::printf("%s: %d demonstrations, %d commands replayed; %zu versions published, %zu in "
                  "the log\n",
                  log.c_str(), r.demonstrations, r.commands, r.replayed.size(), r.logged.size());
      for (const std::string& e : r.events) std::printf("  %s\n", e.c_str());
      for (const auto& p : r.replayed) {
        char file[32];
        std::snprintf(file, sizeof file, "v%06d.json", p.version);
        std::printf("  %s v%d -> %s\n", p.name.c_str(), p.version,
                    (std::filesystem::path(store) / "models" /
                     kitt::learner::Store::safeName(p.name) / file)
                        .string()
                        .c_str());
      }
      if (!check) continue;
      if (r.replayed.size() != r.logged.size()) {
        std::printf("  check: %zu versions made, the log has %zu\n", r.replayed.size(),
                    r.logged.size());
        ++mismatches;
      }
      for (size_t i = 0; i < std::min(r.replayed.size(), r.logged.size()); ++i) {
        const std::string d = kitt::tools::comparePrimitives(r.replayed[i], r.logged[i]);
        std::printf("  check %s v%d: %s\n", r.logged[i].name.c_str(), r.logged[i].version,
                    d.empty() ? "identical to the log" : d.c_str());
        mismatches += d.empty() ? 0 : 1;
      }
    }
    if (mismatches > 0) {
      std::fprintf(stderr, "kitt-log2model: %d difference(s) from the logged PRIMITIVE messages\n",
                   mismatches);
      return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-log2model: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
