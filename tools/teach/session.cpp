#include "session.hpp"

#include <readline/history.h>
#include <readline/readline.h>
#include <unistd.h>

#include <algorithm>
#include <sys/select.h>

#include <atomic>
#include <chrono>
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

KeyDecision decideKeys(std::string& pending, bool quiet) {
  KeyDecision d;
  if (pending == "\x1b") {
    // A lone Esc is STOP; the start of a sequence (arrow keys, Alt-x) waits for its rest.
    if (quiet) {
      d.stop = true;
      pending.clear();
    }
    return d;
  }
  d.to_readline.swap(pending);
  return d;
}

std::string statusPrompt(const BusSnapshot& bus, int width) {
  std::string status = statusLine(bus);
  // Room for the command being typed: the status gives way to at least 24 columns.
  const size_t frame = std::string("[] kitt> ").size();
  if (width > 0) {
    const size_t room = static_cast<size_t>(std::max(width - 24, 0));
    const size_t keep = room > frame + 3 ? room - frame : 3;
    if (status.size() > keep) status = status.substr(0, keep - 3) + "...";
  }
  return "[" + status + "] kitt> ";
}

namespace {

// One line of the console: a command, help, or quit. False when the session ends.
bool handleLine(TeachNode& node, const std::string& line, double timeout_s, bool terminal) {
  if (splitWords(line).empty()) return true;
  if (terminal) add_history(line.c_str());
  if (isQuit(line)) return false;
  if (splitWords(line) == std::vector<std::string>{"help"}) {
    std::fputs(commandHelp(), stdout);
    return true;
  }
  const Parsed parsed = parseCommand(splitWords(line));
  if (!parsed.request) {
    std::printf("%s\n", parsed.error.c_str());
    return true;
  }
  const Outcome o = node.run(*parsed.request, newSequence(), timeout_s);
  std::fputs(o.out.c_str(), stdout);
  std::fputs(o.err.c_str(), stdout);
  std::printf("(exit %d)\n", o.exit_code);
  if (g_interrupt.exchange(false)) sendStop("Ctrl-C");
  return true;
}

// Without a terminal: the lines as they come, a status line before each.
void runPiped(TeachNode& node, double timeout_s) {
  while (true) {
    std::printf("[%s]\n", statusLine(node.bus()).c_str());
    std::fflush(stdout);
    g_interrupt = false;
    char* raw = readline("");
    if (g_interrupt.exchange(false)) {
      if (raw != nullptr) std::free(raw);
      sendStop("Ctrl-C");
      continue;
    }
    if (raw == nullptr) break;  // end of input
    const std::string line = raw;
    std::free(raw);
    if (!handleLine(node, line, timeout_s, false)) break;
  }
}

// The terminal: readline's callback interface in a select() loop on the keyboard and the bus,
// so the status in the prompt follows the bus while it waits, and a lone Esc can be told from
// the start of an escape sequence.
std::string g_feed;           // bytes for readline, one per rl_callback_read_char()
bool g_session_done = false;
double g_line_timeout_s = 2.0;

int feedGetc(FILE*) {
  if (g_feed.empty()) return EOF;
  const auto c = static_cast<unsigned char>(g_feed.front());
  g_feed.erase(0, 1);
  return c;
}

// readline asks whether the rest of a key sequence is there (after an Esc): in the feed.
int feedAvailable() { return g_feed.empty() ? 0 : 1; }

void onLine(char* raw) {
  if (raw == nullptr) {  // Ctrl-D on an empty line
    std::printf("\n");
    g_session_done = true;
    return;
  }
  const std::string line = raw;
  std::free(raw);
  if (!handleLine(*g_node, line, g_line_timeout_s, true)) g_session_done = true;
}

void runTerminal(TeachNode& node, double timeout_s) {
  constexpr int kEscWaitMs = 50;       // an escape sequence's bytes come closer than this
  constexpr int kStatusPeriodMs = 200; // the prompt's status follows the bus at 5 Hz
  g_line_timeout_s = timeout_s;
  g_session_done = false;
  rl_catch_signals = 0;  // SIGINT stays ours (onInterrupt): STOP
  rl_getc_function = &feedGetc;
  rl_input_available_hook = &feedAvailable;
  int rows = 0;
  int cols = 0;
  rl_get_screen_size(&rows, &cols);
  std::string prompt = statusPrompt(node.bus(), cols);
  rl_callback_handler_install(prompt.c_str(), &onLine);
  std::string pending;
  auto last_status = std::chrono::steady_clock::now();
  while (!g_session_done) {
    fd_set fds;
    FD_ZERO(&fds);
    FD_SET(STDIN_FILENO, &fds);
    const int bus_fd = node.fileno();
    if (bus_fd >= 0) FD_SET(bus_fd, &fds);
    const int wait_ms = pending.empty() ? kStatusPeriodMs : kEscWaitMs;
    timeval tv{0, wait_ms * 1000};
    const int ready = select(std::max(STDIN_FILENO, bus_fd) + 1, &fds, nullptr, nullptr, &tv);
    if (g_interrupt.exchange(false)) {
      std::printf("\n");
      sendStop("Ctrl-C");
      rl_replace_line("", 0);
      rl_on_new_line();
      rl_redisplay();
      continue;
    }
    if (ready < 0) continue;  // EINTR
    if (ready > 0 && bus_fd >= 0 && FD_ISSET(bus_fd, &fds)) node.poll();
    bool typed = false;
    if (ready > 0 && FD_ISSET(STDIN_FILENO, &fds)) {
      char buf[64];
      const ssize_t n = ::read(STDIN_FILENO, buf, sizeof(buf));
      if (n <= 0) break;  // the terminal went away
      pending.append(buf, static_cast<size_t>(n));
      typed = true;
    }
    const KeyDecision keys = decideKeys(pending, !typed && !pending.empty());
    if (keys.stop) {
      std::printf("\n");
      sendStop("Esc");
      rl_on_new_line();
      rl_redisplay();
    }
    g_feed += keys.to_readline;
    while (!g_feed.empty() && !g_session_done) rl_callback_read_char();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_status >= std::chrono::milliseconds(kStatusPeriodMs)) {
      last_status = now;
      rl_get_screen_size(&rows, &cols);
      const std::string next = statusPrompt(node.bus(), cols);
      if (next != prompt) {
        prompt = next;
        rl_set_prompt(prompt.c_str());
        rl_forced_update_display();
      }
    }
  }
  rl_callback_handler_remove();
  g_feed.clear();
}

}  // namespace

int runSession(TeachNode& node, double timeout_s) {
  g_node = &node;
  g_timeout_s = timeout_s;
  const bool terminal = ::isatty(STDIN_FILENO) != 0;
  struct sigaction sa {};
  sa.sa_handler = &onInterrupt;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  // The state heard so far.
  node.run(*parseCommand({"status"}).request, 0, std::min(timeout_s, 1.5));
  if (terminal) {
    rl_bind_key(' ', &onSpace);
    std::printf("kitt-teach session: commands as kitt-teach's (help), quit to leave; STOP: Esc, "
                "space on an empty line, Ctrl-C, or stop\n");
    runTerminal(node, timeout_s);
  } else {
    runPiped(node, timeout_s);
  }
  // Never leave the arm moving.
  return sendStop("leaving") == kExitTaken ? 0 : kExitNoReply;
}

}  // namespace kitt::teach
