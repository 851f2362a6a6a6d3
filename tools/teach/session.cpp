#include "session.hpp"

#include <readline/history.h>
#include <readline/readline.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "kitt/teach_command_t.hpp"

namespace kitt::teach {

namespace {

std::atomic<bool> g_interrupt{false};
TeachNode* g_node = nullptr;
double g_timeout_s = 2.0;

void onInterrupt(int) { g_interrupt = true; }

Request stopRequest() { return *parseCommand({"stop"}).request; }

int sendStop(const char* why) {
  const Outcome o = g_node->run(stopRequest(), newSequence(), g_timeout_s);
  std::printf("%s: %s", why, o.exit_code == kExitTaken ? "STOP taken\n" : o.err.c_str());
  std::fflush(stdout);
  return o.exit_code;
}

// Ctrl-C while readline waits for a key: STOP now (readline calls this after a signal).
int onSignalEvent() {
  if (g_interrupt.exchange(false)) {
    std::printf("\n");
    sendStop("Ctrl-C");
    rl_on_new_line();
    rl_redisplay();
  }
  return 0;
}

// A space on an empty line is STOP; anywhere else it is a space.
int onSpace(int count, int key) {
  if (rl_end == 0) {
    std::printf("\n");
    sendStop("space");
    rl_on_new_line();
    return 0;
  }
  return rl_insert(count, key);
}

}  // namespace

std::string statusLine(const BusSnapshot& bus) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  if (bus.controller) {
    const kitt::ttc_status_t& c = *bus.controller;
    s << "controller " << modeName(c.mode);
    if (!c.primitive.empty()) {
      s << " " << c.primitive << " v" << c.primitive_version << " " << c.execution_time << " s";
    }
    s << ", |f_e| " << c.force_norm << " N";
    if (!c.contact_link.empty()) s << " on " << c.contact_link;
  } else {
    s << "controller silent";
  }
  s << " | ";
  if (bus.learner) {
    s << "learner " << (bus.learner->busy ? "busy" : "idle");
    for (const kitt::learner_primitive_status_t& p : bus.learner->primitives) {
      s << ", " << p.name << " v" << p.version;
    }
  } else {
    s << "learner silent";
  }
  s << " | ";
  const char* source = bus.simulator ? "simulator" : "driver";
  if (bus.fri) {
    s << source << " " << (bus.fri->holding ? "holding (" + bus.fri->hold_reason + ")" : "following");
  } else {
    s << source << (bus.statuses > 0 ? " publishing" : " silent");
  }
  return s.str();
}

bool isQuit(const std::string& line) {
  const std::vector<std::string> w = splitWords(line);
  return w.size() == 1 && (w[0] == "quit" || w[0] == "exit");
}

int runSession(TeachNode& node, double timeout_s) {
  g_node = &node;
  g_timeout_s = timeout_s;
  const bool terminal = ::isatty(STDIN_FILENO) != 0;
  struct sigaction sa {};
  sa.sa_handler = &onInterrupt;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  if (terminal) {
    rl_bind_key(' ', &onSpace);
    rl_signal_event_hook = &onSignalEvent;
    std::printf("kitt-teach session: commands as kitt-teach's (help), quit to leave; STOP: space "
                "on an empty line, Ctrl-C, or stop\n");
  }
  // The state heard so far, then one line before each prompt.
  node.run(*parseCommand({"status"}).request, 0, std::min(timeout_s, 1.5));
  while (true) {
    std::printf("[%s]\n", statusLine(node.bus()).c_str());
    std::fflush(stdout);
    g_interrupt = false;
    char* raw = readline(terminal ? "kitt> " : "");
    if (g_interrupt.exchange(false)) {
      if (raw != nullptr) std::free(raw);
      sendStop("Ctrl-C");
      continue;
    }
    if (raw == nullptr) break;  // end of input
    const std::string line = raw;
    std::free(raw);
    if (splitWords(line).empty()) continue;
    if (terminal) add_history(line.c_str());
    if (isQuit(line)) break;
    if (splitWords(line) == std::vector<std::string>{"help"}) {
      std::fputs(commandHelp(), stdout);
      continue;
    }
    const Parsed parsed = parseCommand(splitWords(line));
    if (!parsed.request) {
      std::printf("%s\n", parsed.error.c_str());
      continue;
    }
    const Outcome o = node.run(*parsed.request, newSequence(), timeout_s);
    std::fputs(o.out.c_str(), stdout);
    std::fputs(o.err.c_str(), stdout);
    std::printf("(exit %d)\n", o.exit_code);
    if (g_interrupt.exchange(false)) sendStop("Ctrl-C");
  }
  // Never leave the arm moving.
  return sendStop("leaving") == kExitTaken ? 0 : kExitNoReply;
}

}  // namespace kitt::teach
