#include "teach.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>

#include "kitt/codec/teach_reply.hpp"
#include "kitt/teach_command_t.hpp"

namespace kitt::teach {

namespace {

using T = kitt::teach_command_t;
const char* const kController = "controller";
const char* const kLearner = "learner";

std::string join(const std::vector<std::string>& words, const char* sep = " ") {
  std::string s;
  for (const std::string& w : words) s += (s.empty() ? "" : sep) + w;
  return s;
}

// NAME=VALUE with a number that is the whole of VALUE.
bool parseAssignment(const std::string& word, std::pair<std::string, double>& out,
                     std::string& error) {
  const size_t eq = word.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == word.size()) {
    error = "'" + word + "' is not NAME=VALUE";
    return false;
  }
  const std::string value = word.substr(eq + 1);
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (end == value.c_str() || *end != '\0') {
    error = "'" + value + "' (in " + word + ") is not a number";
    return false;
  }
  out = {word.substr(0, eq), v};
  return true;
}

std::string commandWord(int8_t command) {
  switch (command) {
    case T::TEACH: return "TEACH";
    case T::RECORD_START: return "RECORD_START";
    case T::RECORD_STOP: return "RECORD_STOP";
    case T::EXECUTE: return "EXECUTE";
    case T::STOP: return "STOP";
    case T::HOME: return "HOME";
    case T::SET_PARAMS: return "SET_PARAMS";
    case T::CLEAR_TARGETS: return "CLEAR_TARGETS";
    case T::FIT: return "FIT";
    case T::RESET: return "RESET";
    default: return "command " + std::to_string(command);
  }
}

// v with @p digits decimals, or (digits < 0) as iostreams print it.
std::string fmt(int digits, double v) {
  std::ostringstream s;
  if (digits >= 0) {
    s.setf(std::ios::fixed);
    s.precision(digits);
  }
  s << v;
  return s.str();
}

// The first reply of each receiver.
std::map<std::string, kitt::teach_reply_t> firstReplies(
    const std::vector<kitt::teach_reply_t>& replies) {
  std::map<std::string, kitt::teach_reply_t> first;
  for (const kitt::teach_reply_t& r : replies) first.emplace(r.receiver, r);
  return first;
}



}  // namespace

const char* modeName(int8_t mode) {
  static const char* const kModes[] = {"IDLE",    "TEACH", "WAIT_GRASP", "WAIT_RELEASE",
                                       "EXECUTE", "HOME",  "IMPEDANCE",  "FAULT", "HELD"};
  return mode >= 0 && mode <= kitt::ttc_status_t::MODE_HELD ? kModes[mode] : "unknown";
}

const char* commandHelp() {
  return "commands:\n"
         "  status                    who is alive (controller, learner, driver or simulator) and how\n"
         "  primitives                the learner's primitives: versions, demonstrations, queue\n"
         "  teach                     teach mode: the arm follows the hand\n"
         "  record start NAME         start recording a demonstration of NAME (ee or a link)\n"
         "  record stop NAME          stop it; the demonstration goes to the learner\n"
         "  fit NAME                  the learner fits NAME from its batch demonstrations\n"
         "  execute NAME [impedance=1]  execute the newest version of NAME (ee)\n"
         "  stop                      stop what runs and hold\n"
         "  home                      move to the home configuration\n"
         "  clear                     forget the grasp and release positions\n"
         "  set NAME=VALUE...         set parameters (controller: fi, fs, c, k_ee, ...; learner: eta, states, ...)\n"
         "  reset NAME                the learner forgets NAME (its files are kept)\n"
         "  session                   an interactive console with these commands and a live status\n"
         "                            (STOP: Esc, space on an empty line, Ctrl-C, or stop; leaving\n"
         "                            sends STOP)\n"
         "  run SCRIPT                these commands from a file, one a line (# comments), and waits:\n"
         "                            wait primitive NAME vN | wait mode MODE | wait rest |\n"
         "                            wait time S (robot time), each [timeout S]\n"
         "exit codes: 0 taken, 2 usage, 3 refused (reason on stderr), 4 no reply in time\n";
}

std::vector<std::string> splitWords(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> w;
  for (std::string s; in >> s;) w.push_back(s);
  return w;
}

Parsed parseCommand(const std::vector<std::string>& words) {
  Parsed p;
  if (words.empty()) {
    p.error = "no command given";
    return p;
  }
  Request r;
  r.text = join(words);
  const std::string& verb = words[0];
  const size_t n = words.size();
  auto usage = [&](const std::string& why) {
    p.error = why;
    return p;
  };
  auto exactly = [&](size_t count, const char* form) -> bool {
    if (n == count) return true;
    p.error = std::string("usage: ") + form;
    return false;
  };
  auto controllerCommand = [&](int8_t command, std::string primitive = "") {
    r.command = command;
    r.primitive = std::move(primitive);
    r.receivers = {kController};
    p.request = r;
    return p;
  };
  if (verb == "status" || verb == "primitives") {
    if (!exactly(1, verb == "status" ? "status" : "primitives")) return p;
    r.kind = verb == "status" ? Request::Kind::kStatus : Request::Kind::kPrimitives;
    p.request = r;
    return p;
  }
  if (verb == "teach") return exactly(1, "teach") ? controllerCommand(T::TEACH) : p;
  if (verb == "stop") return exactly(1, "stop") ? controllerCommand(T::STOP) : p;
  if (verb == "home") return exactly(1, "home") ? controllerCommand(T::HOME) : p;
  if (verb == "clear") return exactly(1, "clear") ? controllerCommand(T::CLEAR_TARGETS) : p;
  if (verb == "record") {
    if (n != 3 || (words[1] != "start" && words[1] != "stop")) {
      return usage("usage: record start NAME | record stop NAME");
    }
    return controllerCommand(words[1] == "start" ? T::RECORD_START : T::RECORD_STOP, words[2]);
  }
  if (verb == "execute") {
    if (n < 2) return usage("usage: execute NAME [impedance=1]");
    for (size_t k = 2; k < n; ++k) {
      std::pair<std::string, double> a;
      if (!parseAssignment(words[k], a, p.error)) return p;
      r.params.push_back(a);
    }
    return controllerCommand(T::EXECUTE, words[1]);
  }
  if (verb == "fit" || verb == "reset") {
    if (!exactly(2, verb == "fit" ? "fit NAME" : "reset NAME")) return p;
    r.command = verb == "fit" ? T::FIT : T::RESET;
    r.primitive = words[1];
    r.receivers = {kLearner};
    p.request = r;
    return p;
  }
  if (verb == "set") {
    if (n < 2) return usage("usage: set NAME=VALUE...");
    std::set<std::string> names;
    for (size_t k = 1; k < n; ++k) {
      std::pair<std::string, double> a;
      if (!parseAssignment(words[k], a, p.error)) return p;
      if (!names.insert(a.first).second) return usage("parameter '" + a.first + "' given twice");
      r.params.push_back(a);
    }
    r.command = T::SET_PARAMS;
    r.receivers = {kController, kLearner};
    p.request = r;
    return p;
  }
  return usage("unknown command '" + verb + "'");
}

kitt::teach_command_t commandMessage(const Request& request, int32_t sequence, int64_t utime) {
  return codec::makeCommand(request.command, request.primitive, request.params, sequence, utime);
}

bool answers(const kitt::teach_reply_t& reply, int32_t sequence, int8_t command) {
  return reply.sequence == sequence && reply.command == command;
}

bool complete(const Request& request, const std::vector<kitt::teach_reply_t>& replies) {
  const auto first = firstReplies(replies);
  return std::all_of(request.receivers.begin(), request.receivers.end(),
                     [&](const std::string& r) { return first.count(r) != 0; });
}

Outcome decide(const Request& request, const std::vector<kitt::teach_reply_t>& replies,
               double timeout_s) {
  Outcome o;
  const auto first = firstReplies(replies);
  const std::string what = commandWord(request.command);
  std::vector<std::string> missing;
  bool refused = false;
  for (const std::string& receiver : request.receivers) {
    const auto it = first.find(receiver);
    if (it == first.end()) {
      missing.push_back(receiver);
      continue;
    }
    const kitt::teach_reply_t& r = it->second;
    if (r.result == kitt::teach_reply_t::REFUSED) {
      refused = true;
      o.err += receiver + " refused " + what + ": " + r.reason + "\n";
    } else if (r.result == kitt::teach_reply_t::TAKEN) {
      o.out += receiver + " took " + what + (r.reason.empty() ? "" : ": " + r.reason) + "\n";
    } else if (request.command != T::SET_PARAMS) {
      refused = true;  // IGNORED is for SET_PARAMS only: a receiver that does not know it
      o.err += receiver + " ignored " + what + (r.reason.empty() ? "" : ": " + r.reason) + "\n";
    }
  }
  const std::string waited = fmt(-1, timeout_s);
  if (refused) {
    o.exit_code = kExitRefused;
    return o;
  }
  if (request.command == T::SET_PARAMS) {
    std::set<std::string> set_by_someone;
    for (const auto& [receiver, r] : first) {
      if (r.result == kitt::teach_reply_t::TAKEN) {
        set_by_someone.insert(r.params.begin(), r.params.end());
      }
    }
    std::vector<std::string> unset;
    for (const auto& [name, value] : request.params) {
      if (set_by_someone.count(name) == 0) unset.push_back(name);
    }
    if (unset.empty()) {
      o.exit_code = kExitTaken;
      if (!missing.empty()) {
        o.err += "no reply from " + join(missing, ", ") + " within " + waited +
                 " s (no parameter of the command was left to it)\n";
      }
      return o;
    }
    if (missing.empty()) {
      o.exit_code = kExitRefused;
      for (const std::string& name : unset) {
        o.err += "unknown parameter '" + name + "': no receiver (" + join(request.receivers, ", ") +
                 ") has it\n";
      }
      return o;
    }
    o.exit_code = kExitNoReply;
    o.err += "no reply from " + join(missing, ", ") + " within " + waited + " s; not set: " +
             join(unset, ", ") + "\n";
    return o;
  }
  if (!missing.empty()) {
    o.exit_code = kExitNoReply;
    o.err += "no reply from " + join(missing, ", ") + " to " + what + " within " + waited + " s\n";
    return o;
  }
  o.exit_code = kExitTaken;
  return o;
}

bool statusComplete(const BusSnapshot& bus) {
  return bus.controller.has_value() && bus.learner.has_value() &&
         (bus.fri.has_value() || bus.simulator);
}

Outcome describeStatus(const BusSnapshot& bus, double listened_s) {
  Outcome o;
  std::ostringstream s;
  const std::string silent = "not heard in " + fmt(-1, listened_s) + " s";
  if (bus.controller) {
    const kitt::ttc_status_t& c = *bus.controller;
    s << "controller: mode " << modeName(c.mode)
      << (c.mode == kitt::ttc_status_t::MODE_HELD ? " (the driver held the arm)" : "");
    if (!c.primitive.empty()) {
      s << " " << c.primitive << " v" << c.primitive_version << " at "
        << fmt(2, c.execution_time) << " s";
    }
    s << "; weights";
    for (int i = 0; i < c.num_stacks && i < static_cast<int>(c.weights.size()); ++i) {
      s << " " << c.stack_names[static_cast<size_t>(i)] << " "
        << fmt(2, c.weights[static_cast<size_t>(i)]);
    }
    s << "; |f_e| " << fmt(1, c.force_norm) << " N"
      << (c.contact_link.empty() ? "" : " on " + c.contact_link) << "; EE error "
      << fmt(1, c.ee_position_error * 1e3) << " mm; last command " << c.last_command_sequence
      << "; rejected inputs " << c.rejected_inputs << ", overruns " << c.overruns << "\n";
  } else {
    s << "controller: " << silent << " (TTC_STATUS)\n";
  }
  if (bus.learner) {
    const kitt::learner_status_t& l = *bus.learner;
    s << "learner: " << (l.busy ? "busy" : "idle") << "; primitives";
    if (l.primitives.empty()) s << " none";
    int errors = 0;
    std::string last_error;
    for (const kitt::learner_primitive_status_t& p : l.primitives) {
      s << " " << p.name << " v" << p.version;
      errors += p.errors;
      if (!p.last_error.empty()) last_error = p.name + ": " + p.last_error;
    }
    s << "; errors " << errors;
    if (!last_error.empty()) s << " (last: " << last_error << ")";
    if (!bus.learner_last_event.empty()) s << "; last event: " << bus.learner_last_event;
    s << "\n";
  } else {
    s << "learner: " << silent << " (LEARNER_STATUS)\n";
  }
  const char* source = bus.simulator ? "simulator" : "driver";
  if (bus.fri) {
    static const char* const kQuality[] = {"unacceptable", "bad", "ok", "perfect"};
    static const char* const kState[] = {"off", "monitor", "command"};
    const kitt::lwr_fri_state_t& f = *bus.fri;
    s << source << ": FRI "
      << (f.fri_state >= 0 && f.fri_state < 3 ? kState[f.fri_state] : "unknown") << ", quality "
      << (f.quality >= 0 && f.quality < 4 ? kQuality[f.quality] : "unknown") << "; "
      << (f.holding ? "holding (" + f.hold_reason + ")" : "not holding") << "; commands rejected "
      << f.commands_rejected << ", stale " << f.commands_stale << "\n";
  } else if (bus.simulator || bus.statuses > 0) {
    s << source << ": LWR_STATUS heard (" << bus.statuses << " messages), no LWR_FRI_STATE\n";
  } else {
    s << "driver or simulator: " << silent << " (LWR_STATUS, LWR_FRI_STATE)\n";
  }
  if (bus.statuses > 0) s << "robot clock: " << fmt(3, static_cast<double>(bus.status_utime) * 1e-6) << " s\n";
  o.out = s.str();
  const bool anything = bus.controller || bus.learner || bus.fri || bus.simulator || bus.statuses > 0;
  o.exit_code = anything ? kExitTaken : kExitNoReply;
  if (!anything) o.err = "nothing heard on the bus in " + fmt(-1, listened_s) + " s\n";
  return o;
}

Outcome describePrimitives(const BusSnapshot& bus, double listened_s) {
  Outcome o;
  if (!bus.learner) {
    o.exit_code = kExitNoReply;
    o.err = "no LEARNER_STATUS in " + fmt(-1, listened_s) + " s: is kitt-learner running?\n";
    return o;
  }
  std::ostringstream s;
  if (bus.learner->primitives.empty()) s << "no primitives\n";
  for (const kitt::learner_primitive_status_t& p : bus.learner->primitives) {
    s << p.name << " v" << p.version << ": " << p.num_demonstrations << " demonstrations, queue "
      << p.queue_length;
    for (auto it = bus.primitives.rbegin(); it != bus.primitives.rend(); ++it) {
      if (it->name == p.name && it->version == p.version) {
        s << ", " << it->num_states << " states, " << fmt(2, it->duration) << " s";
        break;
      }
    }
    if (p.version > 0) s << ", log-likelihood " << fmt(1, p.log_likelihood);
    s << ", errors " << p.errors;
    if (!p.last_error.empty()) s << " (last: " << p.last_error << ")";
    s << "\n";
  }
  o.out = s.str();
  o.exit_code = kExitTaken;
  return o;
}

}  // namespace kitt::teach
