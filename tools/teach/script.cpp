#include "script.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "kitt/ttc_status_t.hpp"
#include "teach_node.hpp"

namespace kitt::teach {

namespace {

int64_t microseconds(double s) { return std::llround(s * 1e6); }

// A positive finite number, the whole word.
bool parsePositive(const std::string& word, double& out) {
  if (word.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(word.c_str(), &end);
  if (errno != 0 || end != word.c_str() + word.size() || !std::isfinite(v) || v <= 0.0) {
    return false;
  }
  out = v;
  return true;
}

// "vN", N >= 1.
bool parseVersion(const std::string& word, int& out) {
  if (word.size() < 2 || word[0] != 'v') return false;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(word.c_str() + 1, &end, 10);
  if (errno != 0 || end != word.c_str() + word.size() || v < 1 || v > 1'000'000'000) return false;
  out = static_cast<int>(v);
  return true;
}

bool parseMode(const std::string& word, int8_t& out) {
  for (int8_t m = 0; m <= kitt::ttc_status_t::MODE_HELD; ++m) {
    if (word == modeName(m)) {
      out = m;
      return true;
    }
  }
  return false;
}

std::string modeList() {
  std::string s;
  for (int8_t m = 0; m <= kitt::ttc_status_t::MODE_HELD; ++m) {
    s += (m == 0 ? "" : ", ") + std::string(modeName(m));
  }
  return s;
}

// Parses a `wait ...` step's words into @p step; returns why not, or "".
std::string parseWait(std::vector<std::string> w, double default_timeout_s, ScriptStep& step) {
  step.timeout_s = default_timeout_s;
  bool timeout_given = false;
  if (w.size() >= 3 && w[w.size() - 2] == "timeout") {
    timeout_given = true;
    if (!parsePositive(w.back(), step.timeout_s) || step.timeout_s > 86400.0) {
      return "timeout '" + w.back() + "': expected seconds, 0 < timeout <= 86400";
    }
    w.resize(w.size() - 2);
  }
  const std::string what = w.size() >= 2 ? w[1] : "";
  if (what == "primitive") {
    if (w.size() != 4) return "usage: wait primitive NAME vN [timeout S]";
    step.kind = ScriptStep::Kind::kWaitPrimitive;
    step.name = w[2];
    if (!parseVersion(w[3], step.version)) {
      return "version '" + w[3] + "': expected v1, v2, ...";
    }
    return "";
  }
  if (what == "mode") {
    if (w.size() != 3) return "usage: wait mode MODE [timeout S]";
    step.kind = ScriptStep::Kind::kWaitMode;
    if (!parseMode(w[2], step.mode)) return "mode '" + w[2] + "': expected one of " + modeList();
    return "";
  }
  if (what == "rest") {
    if (w.size() != 2) return "usage: wait rest [timeout S]";
    step.kind = ScriptStep::Kind::kWaitRest;
    return "";
  }
  if (what == "time") {
    if (w.size() != 3) return "usage: wait time S [timeout T]";
    step.kind = ScriptStep::Kind::kWaitTime;
    if (!parsePositive(w[2], step.duration_s)) {
      return "time '" + w[2] + "': expected seconds of robot time > 0";
    }
    // Without a timeout of its own, a wait for robot time allows that time plus the default.
    if (!timeout_given) step.timeout_s = step.duration_s + default_timeout_s;
    return "";
  }
  return "unknown wait '" + what + "' (primitive, mode, rest or time)";
}

std::string describeWait(const ScriptStep& step) {
  std::ostringstream s;
  switch (step.kind) {
    case ScriptStep::Kind::kWaitPrimitive:
      s << step.name << " v" << step.version << " not published";
      break;
    case ScriptStep::Kind::kWaitMode: s << "controller not in mode " << modeName(step.mode); break;
    case ScriptStep::Kind::kWaitRest: s << "arm not at rest"; break;
    case ScriptStep::Kind::kWaitTime:
      s << step.duration_s << " s of robot time did not pass (LWR_STATUS)";
      break;
    case ScriptStep::Kind::kCommand: break;
  }
  s << " within " << step.timeout_s << " s";
  return s.str();
}

}  // namespace

Script parseScript(const std::string& text, double default_timeout_s) {
  Script script;
  std::istringstream in(text);
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    const std::vector<std::string> w = splitWords(line);
    if (w.empty()) continue;
    ScriptStep step;
    step.line = number;
    step.text = w[0];
    for (size_t k = 1; k < w.size(); ++k) step.text += " " + w[k];
    std::string error;
    if (w[0] == "wait") {
      error = parseWait(w, default_timeout_s, step);
    } else if (w[0] == "session" || w[0] == "run") {
      error = "'" + w[0] + "' is not a script step";
    } else {
      const Parsed parsed = parseCommand(w);
      if (parsed.request) {
        step.request = *parsed.request;
      } else {
        error = parsed.error;
      }
    }
    if (error.empty()) {
      script.steps.push_back(std::move(step));
    } else {
      script.errors.push_back("line " + std::to_string(number) + ": `" + step.text + "`: " +
                              error);
    }
  }
  return script;
}

bool waitDone(const ScriptStep& step, const BusSnapshot& bus, WaitProgress& progress) {
  switch (step.kind) {
    case ScriptStep::Kind::kWaitPrimitive: {
      for (const kitt::primitive_t& p : bus.primitives) {
        if (p.name == step.name && p.version >= step.version) return true;
      }
      if (bus.learner) {
        for (const kitt::learner_primitive_status_t& p : bus.learner->primitives) {
          if (p.name == step.name && p.version >= step.version) return true;
        }
      }
      return false;
    }
    case ScriptStep::Kind::kWaitMode:
      return bus.controller.has_value() && bus.controller->mode == step.mode;
    case ScriptStep::Kind::kWaitRest: {
      if (bus.statuses == 0 || bus.joint_speed < 0.0) return false;
      if (bus.joint_speed >= kRestSpeed) {
        progress.rest_since = -1;
        return false;
      }
      if (progress.rest_since < 0) progress.rest_since = bus.status_utime;
      return bus.status_utime - progress.rest_since >= microseconds(kRestTime);
    }
    case ScriptStep::Kind::kWaitTime: {
      if (bus.statuses == 0) return false;
      if (progress.start_utime < 0) progress.start_utime = bus.status_utime;
      return bus.status_utime - progress.start_utime >= microseconds(step.duration_s);
    }
    case ScriptStep::Kind::kCommand: break;
  }
  return false;
}

namespace {

// After a failed step: STOP, so that a failed script never leaves the arm moving.
void stopAfterFailure(TeachNode& node, const std::string& script_name, double timeout_s,
                      std::FILE* err) {
  const Outcome o = node.run(*parseCommand({"stop"}).request, newSequence(), timeout_s);
  std::fprintf(err, "%s: STOP after the failure: %s", script_name.c_str(),
               o.exit_code == kExitTaken ? "taken\n" : o.err.c_str());
}

}  // namespace

int runScript(TeachNode& node, const Script& script, const std::string& script_name,
              double timeout_s, std::FILE* out, std::FILE* err) {
  for (const ScriptStep& step : script.steps) {
    const std::string where = script_name + ":" + std::to_string(step.line) + ": " + step.text;
    std::fprintf(out, "%s\n", where.c_str());
    std::fflush(out);
    if (step.kind == ScriptStep::Kind::kCommand) {
      const Outcome o = node.run(step.request, newSequence(), timeout_s);
      std::fputs(o.out.c_str(), out);
      std::fflush(out);
      if (o.exit_code != kExitTaken) {
        std::fprintf(err, "%s: failed (exit %d): %s", where.c_str(), o.exit_code, o.err.c_str());
        if (o.err.empty() || o.err.back() != '\n') std::fputc('\n', err);
        stopAfterFailure(node, script_name, timeout_s, err);
        return o.exit_code;
      }
      continue;
    }
    WaitProgress progress;
    const bool done =
        node.waitFor([&] { return waitDone(step, node.bus(), progress); }, step.timeout_s);
    if (!done) {
      std::fprintf(err, "%s: failed (exit %d): %s\n", where.c_str(), kExitNoReply,
                   describeWait(step).c_str());
      stopAfterFailure(node, script_name, timeout_s, err);
      return kExitNoReply;
    }
    std::fprintf(out, "  done\n");
  }
  return kExitTaken;
}

}  // namespace kitt::teach
