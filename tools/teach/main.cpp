// kitt-teach: the operator's tool. One command at a time with its reply (TEACH_REPLY).

#include <CLI/CLI.hpp>
#include <lcm/lcm-cpp.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "kitt/bus/bus.hpp"
#include "script.hpp"
#include "session.hpp"
#include "teach.hpp"
#include "teach_node.hpp"
#include "kitt/bus/channel_options.hpp"

int main(int argc, char** argv) {
  using namespace kitt::teach;
  CLI::App app{"kitt-teach: send one operator command to kitt (controller, learner) and wait for "
               "its reply, or report who is alive"};
  app.footer(commandHelp());
  const char* env_url = std::getenv("LCM_DEFAULT_URL");
  std::string url = env_url != nullptr ? env_url : "";
  double timeout_s = 2.0;
  app.add_option("--lcm-url", url, "LCM URL (default $LCM_DEFAULT_URL)");
  app.add_option("--timeout", timeout_s, "seconds to wait for the replies (resending meanwhile)")
      ->capture_default_str();
  kitt::channels::ArmChannels arm;
  kitt::bus::addChannelOptions(app, arm);
  app.prefix_command();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitUsage;
  }
  if (!std::isfinite(timeout_s) || timeout_s <= 0.0 || timeout_s > 3600.0) {
    std::fprintf(stderr, "kitt-teach: --timeout %g s: expected 0 < timeout <= 3600\n", timeout_s);
    return kExitUsage;
  }
  const std::vector<std::string> words = app.remaining();
  const bool session = words.size() == 1 && words[0] == "session";
  const bool run = !words.empty() && words[0] == "run";
  Script script;
  if (run) {
    if (words.size() != 2) {
      std::fprintf(stderr, "kitt-teach: usage: run SCRIPT\n");
      return kExitUsage;
    }
    std::ifstream file(words[1]);
    std::stringstream text;
    text << file.rdbuf();
    if (!file) {
      std::fprintf(stderr, "kitt-teach: cannot read the script '%s'\n", words[1].c_str());
      return kExitUsage;
    }
    script = parseScript(text.str(), timeout_s);
    for (const std::string& e : script.errors) {
      std::fprintf(stderr, "kitt-teach: %s: %s\n", words[1].c_str(), e.c_str());
    }
    if (!script.errors.empty()) return kExitUsage;
  }
  const Parsed parsed = session || run ? Parsed{} : parseCommand(words);
  if (!session && !run && !parsed.request) {
    std::fprintf(stderr, "kitt-teach: %s\n%s", parsed.error.c_str(), commandHelp());
    return kExitUsage;
  }
  try {
    const std::unique_ptr<lcm::LCM> bus = kitt::bus::open(url, "kitt-teach");
    lcm::LCM& lcm = *bus;
    TeachNode node(lcm, arm);
    if (session) return runSession(node, timeout_s);
    if (run) return runScript(node, script, words[1], timeout_s, stdout, stderr);
    const Outcome o = node.run(*parsed.request, newSequence(), timeout_s);
    std::fputs(o.out.c_str(), stdout);
    std::fputs(o.err.c_str(), stderr);
    return o.exit_code;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kitt-teach: %s\n", e.what());
    return 1;
  }
}
