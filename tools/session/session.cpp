#include "kitt/bus/bus.hpp"
#include "session.hpp"

#include <lcm/lcm-cpp.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <map>

#include "kitt/codec/codec.hpp"
#include "kitt/codec/teach_reply.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim_cue_t.hpp"
#include "kitt/sim_gate_t.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/ttc_status_t.hpp"
#include "process_group.hpp"

namespace kitt::tools {

namespace fs = std::filesystem;

namespace {

// primitive_version name that stands for any null-space primitive (session.hpp).
constexpr const char* kAnyNullSpace = "null_space";

// A phase's conditions are judged every this much simulated time, µs: ten 1 ms steps per stop of
// the gate (a stop per step cost a quarter of the session's speed). SIM_WORLD comes at 10 Hz, so
// only the controller's conditions are seen up to 10 ms later than they came true, the same
// 10 ms in every run.
constexpr int64_t kJudgePeriodUs = 10'000;

}  // namespace
using core::ConfigError;

int8_t commandFromName(const std::string& name) {
  static const std::map<std::string, int8_t> kNames = {
      {"TEACH", kitt::teach_command_t::TEACH},
      {"RECORD_START", kitt::teach_command_t::RECORD_START},
      {"RECORD_STOP", kitt::teach_command_t::RECORD_STOP},
      {"EXECUTE", kitt::teach_command_t::EXECUTE},
      {"STOP", kitt::teach_command_t::STOP},
      {"HOME", kitt::teach_command_t::HOME},
      {"SET_PARAMS", kitt::teach_command_t::SET_PARAMS},
      {"CLEAR_TARGETS", kitt::teach_command_t::CLEAR_TARGETS},
      {"FIT", kitt::teach_command_t::FIT},
      {"RESET", kitt::teach_command_t::RESET}};
  const auto it = kNames.find(name);
  return it == kNames.end() ? int8_t{-1} : it->second;
}

int8_t modeFromName(const std::string& name) {
  static const std::map<std::string, int8_t> kNames = {
      {"IDLE", kitt::ttc_status_t::MODE_IDLE},
      {"TEACH", kitt::ttc_status_t::MODE_TEACH},
      {"WAIT_GRASP", kitt::ttc_status_t::MODE_WAIT_GRASP},
      {"WAIT_RELEASE", kitt::ttc_status_t::MODE_WAIT_RELEASE},
      {"EXECUTE", kitt::ttc_status_t::MODE_EXECUTE},
      {"HOME", kitt::ttc_status_t::MODE_HOME},
      {"IMPEDANCE", kitt::ttc_status_t::MODE_IMPEDANCE},
      {"FAULT", kitt::ttc_status_t::MODE_FAULT}};
  const auto it = kNames.find(name);
  return it == kNames.end() ? int8_t{-1} : it->second;
}

namespace {

[[noreturn]] void bad(const std::string& path, const std::string& where, const std::string& what) {
  throw ConfigError(path + ": " + where + ": " + what);
}

UntilSpec parseUntil(const std::string& path, const std::string& where, const YAML::Node& n) {
  UntilSpec u;
  if (!n) return u;
  if (!n.IsMap()) bad(path, where, "'until' must be a map of conditions");
  for (const auto& kv : n) {
    const std::string key = kv.first.as<std::string>();
    const YAML::Node& v = kv.second;
    const std::string at = where + ".until." + key;
    if (key == "sim_time") {
      u.sim_time = v.as<double>();
      if (!(*u.sim_time >= 0.0)) bad(path, at, "must be >= 0 s");
    } else if (key == "command_taken") {
      u.command_taken = v.as<std::string>();
      if (*u.command_taken != "controller" && *u.command_taken != "learner" &&
          *u.command_taken != "both") {
        bad(path, at, "expected controller, learner or both, got '" + *u.command_taken + "'");
      }
    } else if (key == "controller_mode") {
      const int8_t m = modeFromName(v.as<std::string>());
      if (m < 0) bad(path, at, "unknown mode '" + v.as<std::string>() + "'");
      u.controller_mode = m;
    } else if (key == "execution_finished") {
      u.execution_finished = v.as<bool>();
    } else if (key == "human_idle") {
      u.human_idle = v.as<bool>();
    } else if (key == "human_inactive") {
      u.human_inactive = v.as<bool>();
    } else if (key == "primitive_version") {
      if (!v["name"]) bad(path, at, "needs 'name'");
      u.version_name = v["name"].as<std::string>();
      u.version_at_least = v["at_least"] ? v["at_least"].as<int>() : 0;
      u.version_increase = v["increase"] ? v["increase"].as<int>() : 0;
      if (u.version_at_least <= 0 && u.version_increase <= 0) {
        bad(path, at, "needs 'at_least' or 'increase' > 0");
      }
    } else if (key == "demonstrations") {
      if (!v["primitive"] || !v["count"]) bad(path, at, "needs 'primitive' and 'count'");
      u.demonstrations_primitive = v["primitive"].as<std::string>();
      u.demonstrations_count = v["count"].as<int>();
    } else {
      bad(path, at, "unknown condition");
    }
  }
  return u;
}

}  // namespace

ScenarioSpec loadScenario(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path + ": cannot open scenario file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": YAML error at line " + std::to_string(e.mark.line + 1) + ": " +
                      e.msg);
  }
  ScenarioSpec s;
  s.path = path;
  try {
    if (!root.IsMap()) bad(path, "top level", "must be a map");
    if (!root["name"]) bad(path, "top level", "missing 'name'");
    s.name = root["name"].as<std::string>();
    s.description = root["description"] ? root["description"].as<std::string>() : "";
    for (const char* proc : {"sim", "controller", "learner"}) {
      if (root[proc]) s.process_args[proc] = root[proc].as<std::vector<std::string>>();
    }
    if (!root["phases"] || !root["phases"].IsSequence() || root["phases"].size() == 0) {
      bad(path, "top level", "'phases' must be a non-empty list");
    }
    int index = 0;
    for (const auto& p : root["phases"]) {
      const std::string where = "phases[" + std::to_string(index++) + "]";
      PhaseSpec phase;
      phase.name = p["name"] ? p["name"].as<std::string>() : where;
      phase.repeat = p["repeat"] ? p["repeat"].as<int>() : 1;
      if (phase.repeat < 1) bad(path, where + ".repeat", "must be >= 1");
      phase.timeout = p["timeout"] ? p["timeout"].as<double>() : 60.0;
      if (!(phase.timeout > 0.0)) bad(path, where + ".timeout", "must be > 0 s");
      int ci = 0;
      for (const auto& c : p["send"]) {
        const std::string at = where + ".send[" + std::to_string(ci++) + "]";
        CommandSpec cmd;
        if (c["cue"]) {
          if (c["command"]) bad(path, at, "a cue for the human is not a command: one of the two");
          cmd.cue = c["cue"].as<std::string>();
          if (cmd.cue.empty()) bad(path, at + ".cue", "expected a name");
          phase.send.push_back(cmd);
          continue;
        }
        if (!c["command"]) bad(path, at, "missing 'command' (or 'cue')");
        cmd.command = commandFromName(c["command"].as<std::string>());
        if (cmd.command < 0) bad(path, at, "unknown command '" + c["command"].as<std::string>() + "'");
        cmd.primitive = c["primitive"] ? c["primitive"].as<std::string>() : "";
        if (c["params"]) {
          for (const auto& kv : c["params"]) {
            cmd.params.emplace_back(kv.first.as<std::string>(), kv.second.as<double>());
          }
        }
        phase.send.push_back(cmd);
      }
      phase.until = parseUntil(path, where, p["until"]);
      s.phases.push_back(phase);
    }
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ": line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  return s;
}

namespace {

// What the session has seen on the bus.
class BusWatcher {
 public:
  BusWatcher(lcm::LCM& lcm, bool watch_driver) : lcm_(lcm) {
    // The session's clock and its sync points come from TTC_STATUS alone: the controller
    // publishes it in the status handler right after the command answering that status, with
    // the status's utime (status_decimation 1, the default), so it marks the same moment as the
    // command. Not watching LWR_STATUS and LWR_COMMAND too takes two thirds of the 1 kHz
    // traffic off this process (five recv() calls per message in LCM's tcpq client).
    lcm_.subscribe(channels::kTtcStatus, &BusWatcher::onTtc, this);
    lcm_.subscribe(channels::kLearnerStatus, &BusWatcher::onLearner, this);
    lcm_.subscribe(channels::kPrimitive, &BusWatcher::onPrimitive, this);
    lcm_.subscribe(channels::kDemonstration, &BusWatcher::onDemonstration, this);
    lcm_.subscribe(channels::kSimWorld, &BusWatcher::onWorld, this);
    // On the FRI path the session starts once the driver follows the controller (LWR_FRI_STATE
    // at 100 Hz); the lockstep sim's session does not watch it.
    if (watch_driver) lcm_.subscribe(channels::kLwrFriState, &BusWatcher::onFriState, this);
  }
  // The driver is in command mode and follows the controller's commands.
  bool driverFollowing() const { return driver_following_; }

  // Phase-relative state: only messages of a later simulated time than the phase's start count
  // for it (those of the start's step may still be arriving when the phase starts).
  void startPhase() {
    phase_start_utime_ = utime_;
    saw_execute_ = false;
    execution_finished_ = false;
    saw_human_ = false;
    human_idle_ = false;
    demos_in_phase_.clear();
    versions_at_phase_start_ = versions_;
  }

  // The conditions on what the controller and the sim publish ("sync": they follow from the
  // statuses, so they hold at the same simulated time in every run). They are judged only at a
  // sync point: right after this process handled the command answering the newest status;
  // everything the controller and the sim published before it has been handled then (one
  // socket each, in order on loopback), and nothing after it exists yet (the gate holds the
  // sim).
  bool syncHolds(const UntilSpec& u, int32_t last_sequence) const {
    if (u.sim_time && (utime_ < 0 || static_cast<double>(utime_ - phase_start_utime_) * 1e-6 <
                                         *u.sim_time)) {
      return false;
    }
    if (u.command_taken && *u.command_taken != "learner" &&
        controller_sequence_ < last_sequence) {
      return false;
    }
    if (u.controller_mode && mode_ != *u.controller_mode) return false;
    if (u.execution_finished && !execution_finished_) return false;
    if (u.human_idle && !human_idle_) return false;
    if (u.human_inactive && (!saw_world_ || human_now_)) return false;
    if (u.demonstrations_primitive) {
      const auto it = demos_in_phase_.find(*u.demonstrations_primitive);
      if (it == demos_in_phase_.end() || it->second < u.demonstrations_count) return false;
    }
    return true;
  }

  // The conditions on the learner ("async": its answers take wall time). The session waits for
  // them with the sim held, so when they come true does not move anything in simulated time.
  bool asyncHolds(const UntilSpec& u, int32_t last_sequence) const {
    if (u.command_taken && *u.command_taken != "controller" &&
        learner_sequence_ < last_sequence) {
      return false;
    }
    if (u.version_name) {
      const int have = deliveredVersion(*u.version_name);
      if (u.version_at_least > 0 && have < u.version_at_least) return false;
      if (u.version_increase > 0 &&
          have < version(versions_at_phase_start_, *u.version_name) + u.version_increase) {
        return false;
      }
    }
    return true;
  }

  // The next sync point is the command answering the status of utime >= @p utime (where the
  // gate stops the sim).
  void syncAt(int64_t utime) { sync_at_ = utime; }
  // True once after the command of a sync point.
  bool takeSyncPoint() {
    const bool s = sync_point_;
    sync_point_ = false;
    return s;
  }
  int64_t commandUtime() const { return command_utime_; }

  int64_t utime() const { return utime_; }
  bool sawStatus() const { return utime_ >= 0; }
  // Refinement demonstrations the learner has not answered yet.
  size_t learnerPending() const { return pending_refinements_.size(); }
  bool sawController() const { return saw_ttc_; }
  bool sawLearner() const { return saw_learner_; }

 private:
  // The newest version of a primitive whose PRIMITIVE this process has received. The controller
  // has it then too: a multicast datagram reaches every socket on loopback in the same send,
  // and the relay (--relay) queues it for every client before anything it reads later, so
  // anything this process sends afterwards (an EXECUTE, or the gate that lets the next status
  // out) reaches the controller after it. (The learner's status lists a version before
  // the PRIMITIVE is on the bus: not enough.)
  int deliveredVersion(const std::string& name) const { return version(delivered_, name); }

  // A primitive named n answers a query for name; kAnyNullSpace stands for any null-space
  // primitive: which link the controller attributes a push near the elbow to depends on the
  // pose (link_3 or link_4).
  static bool matches(const std::string& name, const std::string& n) {
    return name == kAnyNullSpace ? n != "ee" : n == name;
  }

  // The newest version of a primitive in m.
  static int version(const std::map<std::string, int>& m, const std::string& name) {
    int v = 0;
    for (const auto& [n, ver] : m) {
      if (matches(name, n)) v = std::max(v, ver);
    }
    return v;
  }

  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    kitt::ttc_status_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    saw_ttc_ = true;
    // The step the controller has just answered (TTC_STATUS follows its command).
    if (m.utime > command_utime_) {
      utime_ = m.utime;
      command_utime_ = m.utime;
      if (m.utime >= sync_at_) sync_point_ = true;
    }
    controller_sequence_ = m.last_command_sequence;
    // An execution runs in EXECUTE (TTC) or IMPEDANCE (the comparison controller) mode.
    const bool running = m.mode == kitt::ttc_status_t::MODE_EXECUTE ||
                         m.mode == kitt::ttc_status_t::MODE_IMPEDANCE;
    mode_ = m.mode;
    if (m.utime <= phase_start_utime_) return;
    if (running) saw_execute_ = true;
    if (saw_execute_ && !running) execution_finished_ = true;
  }

  void onLearner(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    kitt::learner_status_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    saw_learner_ = true;
    learner_sequence_ = m.last_command_sequence;
    answerRefinements(m.event);
    for (const auto& p : m.primitives) {
      versions_[p.name] = std::max(version(versions_, p.name), static_cast<int>(p.version));
    }
  }

  void onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    kitt::primitive_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    versions_[m.name] = std::max(version(versions_, m.name), static_cast<int>(m.version));
    int& d = delivered_[m.name];
    d = std::max(d, static_cast<int>(m.version));
  }

  void onDemonstration(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    kitt::demonstration_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    // The controller publishes a demonstration in a status handler, after that step's command:
    // it belongs to the step of the last command seen (its own utime is the recording's last
    // status, which for RECORD_STOP is the phase's start).
    if (command_utime_ > phase_start_utime_) ++demos_in_phase_[m.primitive];
    if (m.kind == kitt::demonstration_t::KIND_REFINEMENT) pending_refinements_[m.id] = m.primitive;
  }

  // The learner's answer to a refinement names its demonstration ("refined ee v1 with ID",
  // "fit link_4 from refinement ID", "rejected demonstration ID", "ignored demonstration ID");
  // a failed update names its primitive ("update of P failed"). Its PRIMITIVE is on the bus
  // before that status (LearnerNode::poll).
  void answerRefinements(const std::string& event) {
    if (event.empty() || pending_refinements_.empty() ||
        event.rfind("stored refinement ", 0) == 0) {
      return;
    }
    for (auto it = pending_refinements_.begin(); it != pending_refinements_.end(); ++it) {
      const size_t at = event.find(it->first);
      const size_t end = at + it->first.size();
      const bool whole = at != std::string::npos &&
                         (end == event.size() || !(std::isalnum(static_cast<unsigned char>(
                                                       event[end])) ||
                                                   event[end] == '-' || event[end] == '_'));
      if (whole || event.rfind("update of " + it->second + " failed", 0) == 0) {
        pending_refinements_.erase(it);
        return;
      }
    }
  }

  void onFriState(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    kitt::lwr_fri_state_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    driver_following_ = m.fri_state == kitt::lwr_fri_state_t::FRI_STATE_CMD && !m.holding;
  }

  void onWorld(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    kitt::sim_world_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    saw_world_ = true;
    human_now_ = m.human_active;
    if (m.utime <= phase_start_utime_) return;
    if (m.human_active) saw_human_ = true;
    if (saw_human_ && !m.human_active) human_idle_ = true;
  }

  lcm::LCM& lcm_;
  int64_t utime_ = -1;
  int64_t phase_start_utime_ = 0;
  bool saw_ttc_ = false;
  bool saw_learner_ = false;
  int32_t controller_sequence_ = -1;
  int32_t learner_sequence_ = -1;
  int8_t mode_ = -1;
  bool saw_execute_ = false;
  bool execution_finished_ = false;
  bool saw_human_ = false;
  bool human_idle_ = false;
  bool saw_world_ = false;
  bool human_now_ = false;
  bool driver_following_ = false;
  std::map<std::string, int> versions_;
  std::map<std::string, int> delivered_;  // newest version per primitive seen on PRIMITIVE
  int64_t command_utime_ = -1;
  int64_t sync_at_ = 0;
  bool sync_point_ = false;
  std::map<std::string, int> versions_at_phase_start_;
  std::map<std::string, int> demos_in_phase_;
  std::map<std::string, std::string> pending_refinements_;  // demonstration id -> primitive
};

std::string resolve(const std::string& data_dir, const std::string& arg) {
  // Arguments that name files of the project (relative, existing) become absolute.
  if (arg.empty() || arg[0] == '-' || fs::path(arg).is_absolute()) return arg;
  const fs::path p = fs::path(data_dir) / arg;
  return fs::exists(p) ? p.string() : arg;
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

const char* toString(SessionRobot robot) {
  switch (robot) {
    case SessionRobot::kSim:
      return "sim";
    case SessionRobot::kFriSim:
      return "fri-sim";
    case SessionRobot::kAttach:
      return "attach";
  }
  return "unknown";
}

std::string robotRefusal(const ScenarioSpec& scenario, SessionRobot robot) {
  if (robot == SessionRobot::kSim) return "";
  for (const PhaseSpec& p : scenario.phases) {
    if (p.until.human_idle || p.until.human_inactive) {
      return scenario.path + ": phase '" + p.name + "' waits on the simulated human (" +
             (p.until.human_idle ? "human_idle" : "human_inactive") +
             ", SIM_WORLD), which only the lockstep sim publishes: --robot sim, not " +
             toString(robot);
    }
    for (const CommandSpec& c : p.send) {
      if (c.cue.empty()) continue;
      return scenario.path + ": phase '" + p.name + "' cues the simulated human ('" + c.cue +
             "', SIM_CUE), which only the lockstep sim has: --robot sim, not " + toString(robot);
    }
  }
  return "";
}

ScenarioResult runScenario(const ScenarioSpec& scenario, const SessionOptions& options) {
  ScenarioResult result;
  const bool lockstep = options.robot == SessionRobot::kSim;
  result.error = robotRefusal(scenario, options.robot);
  if (!result.error.empty()) return result;
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(options.run_dir);
  fs::create_directories(options.store_dir);
  result.log_path = (fs::path(options.run_dir) / (scenario.name + ".lcmlog")).string();

  lcm::LCM lcm(options.lcm_url);
  if (!lcm.good()) {
    result.error = "cannot open the LCM bus " + options.lcm_url;
    return result;
  }
  bus::setNoDelay(lcm, options.lcm_url);
  BusWatcher bus(lcm, !lockstep);

  ProcessGroup group;
  // The relay's recording ends once what the stopped processes sent has been relayed: their
  // connections are gone then (TCP's end comes after all its data), and only this process's
  // and the session's watchers' remain.
  auto endRecording = [&] {
    if (options.relay == nullptr) return;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (options.relay->clients() > 1 + options.relay_watchers &&
           std::chrono::steady_clock::now() < deadline) {
      lcm.handleTimeout(10);
    }
    const harness::RecordingCounters c = options.relay->stopRecording();
    if (c.write_errors > 0 && result.error.empty()) {
      result.error = "the relay could not write " + std::to_string(c.write_errors) +
                     " events to " + result.log_path;
    }
  };
  auto args = [&](const std::string& name) {
    std::vector<std::string> out;
    const auto it = scenario.process_args.find(name);
    if (it != scenario.process_args.end()) {
      for (const std::string& a : it->second) out.push_back(resolve(options.data_dir, a));
    }
    return out;
  };
  auto spec = [&](const std::string& name, const std::string& exe,
                  std::vector<std::string> argv) {
    ChildSpec c;
    c.name = name;
    c.argv.push_back(exe);
    for (std::string& a : argv) c.argv.push_back(std::move(a));
    c.log_path = (fs::path(options.run_dir) / (scenario.name + "." + name + ".log")).string();
    return c;
  };
  try {
    if (options.logger && options.relay != nullptr) {
      options.relay->startRecording(result.log_path);
    } else if (options.logger) {
      // kitt-logger, not lcm-logger: lcm-logger's 30-message subscription queue dropped ~5 % of
      // LWR_STATUS (and single TEACH_COMMANDs) at lockstep speed on a loaded machine.
      group.start(spec("kitt-logger", options.bin_dir + "/kitt-logger",
                       {"-q", "--lcm-url=" + options.lcm_url, result.log_path}));
    }
    // The bus reaches every process through LCM_DEFAULT_URL (each also takes a flag, but the
    // environment is the one convention they all share).
    ::setenv("LCM_DEFAULT_URL", options.lcm_url.c_str(), 1);
    std::vector<std::string> controller;
    for (std::string& a : args("controller")) controller.push_back(std::move(a));
    group.start(spec("kitt-controller", options.bin_dir + "/kitt-controller", controller));
    if (options.robot == SessionRobot::kSim) {
      // Gated lockstep: the sim steps only when this process lets it (runPhase below).
      std::vector<std::string> sim = {"--lockstep", "--gate", "--rate", "0"};
      for (std::string& a : args("sim")) sim.push_back(std::move(a));
      if (!options.sensing.empty()) {
        sim.push_back("--sensing");
        sim.push_back(options.sensing);
      }
      group.start(spec("kitt-sim", options.bin_dir + "/kitt-sim", sim));
    } else if (options.robot == SessionRobot::kFriSim) {
      // The FRI path: kitt-fri publishes LWR_STATUS and takes LWR_COMMAND; kitt-sim plays the
      // KRC and the arm toward it, paced by the wall clock (the robot's own pace).
      const std::string port = std::to_string(options.fri_port);
      group.start(spec("kitt-fri", options.bin_dir + "/kitt-fri",
                       {"--bind", "127.0.0.1", "--port", port}));
      std::vector<std::string> sim = {"--fri", "127.0.0.1:" + port, "--fri-cycle",
                                      std::to_string(options.fri_cycle)};
      for (std::string& a : args("sim")) sim.push_back(std::move(a));
      if (!options.sensing.empty()) {
        sim.push_back("--sensing");
        sim.push_back(options.sensing);
      }
      group.start(spec("kitt-sim", options.bin_dir + "/kitt-sim", sim));
    }
  } catch (const std::exception& e) {
    result.error = e.what();
    group.stopAll(2.0, {"kitt-logger"});
    endRecording();
    return result;
  }

  auto fail = [&](const std::string& why) {
    result.error = why;
    group.stopAll(3.0, {"kitt-logger"});
    endRecording();
    result.wall_s = secondsSince(t0);
    return result;
  };
  // Waits until @p done holds, a process dies, the bus fails or the deadline passes.
  auto waitFor = [&](const auto& done, double timeout_s, const std::string& what,
                     std::string& error) {
    const auto start = std::chrono::steady_clock::now();
    // Children are checked every 50 ms, not per message: waitpid() for each of them after
    // every message was a fifth of this process's system calls in a lockstep session.
    auto next_check = start;
    while (!done()) {
      ChildExit exited;
      const auto now = std::chrono::steady_clock::now();
      const bool check = now >= next_check;
      if (check) next_check = now + std::chrono::milliseconds(50);
      if (check && group.pollExited(exited)) {
        error = exited.describe() + " during '" + what + "'; last lines of its log:\n" +
                ProcessGroup::tail((fs::path(options.run_dir) /
                                    (scenario.name + "." + exited.name + ".log"))
                                       .string(),
                                   15);
        return false;
      }
      if (secondsSince(start) > timeout_s) {
        error = "timeout after " + std::to_string(timeout_s) + " s waiting for '" + what + "'";
        return false;
      }
      if (lcm.handleTimeout(20) < 0) {
        error = "the LCM bus failed (handle returned an error)";
        return false;
      }
    }
    return true;
  };

  std::string error;
  if (!waitFor([&] { return bus.sawStatus() && bus.sawController(); }, 30.0,
               "start-up: status and controller on the bus", error)) {
    return fail(error);
  }
  // The robot's time at the start: the lockstep sim's starts at 0, kitt-fri's is the host's.
  const int64_t robot_t0 = lockstep ? 0 : bus.utime();
  // The learner starts last: it republishes its stored primitives when it starts, and the
  // controller must already be listening then.
  try {
    std::vector<std::string> learner = {"--store", options.store_dir};
    for (std::string& a : args("learner")) learner.push_back(std::move(a));
    if (options.raw_refinement) learner.push_back("--raw");
    group.start(spec("kitt-learner", options.bin_dir + "/kitt-learner", learner));
  } catch (const std::exception& e) {
    return fail(e.what());
  }
  if (!waitFor([&] { return bus.sawLearner(); }, 30.0, "start-up: learner on the bus", error)) {
    return fail(error);
  }
  if (!lockstep && !waitFor([&] { return bus.driverFollowing(); }, 60.0,
                            "start-up: the driver in command mode, following the controller",
                            error)) {
    return fail(error);
  }
  // The gate (sim_gate_t): the largest step_until sent so far. The sim stops at the first
  // status of utime >= step_until; the command answering it is the next sync point.
  int64_t granted = 0;
  const auto grant = [&](int64_t until) {
    bus.syncAt(std::max(until, granted));
    if (until <= granted) return;
    granted = until;
    // Without the lockstep sim nothing waits for the gate: the sync points are only the times
    // at which the conditions are judged.
    if (!lockstep) return;
    kitt::sim_gate_t g;
    g.utime = bus.utime();
    g.step_until = until;
    lcm.publish(channels::kSimGate, &g);
  };
  int32_t sequence = 0;
  int phase_number = 0;
  int phase_total = 0;
  for (const PhaseSpec& p : scenario.phases) phase_total += p.repeat;
  for (const PhaseSpec& phase : scenario.phases) {
    for (int r = 0; r < phase.repeat; ++r) {
      ++phase_number;
      const std::string label =
          phase.repeat > 1 ? phase.name + " (" + std::to_string(r + 1) + "/" +
                                 std::to_string(phase.repeat) + ")"
                           : phase.name;
      const auto phase_t0 = std::chrono::steady_clock::now();
      const int64_t sim_t0 = bus.utime();
      bus.startPhase();
      for (const CommandSpec& c : phase.send) {
        if (!c.cue.empty()) {
          kitt::sim_cue_t cue;
          cue.utime = bus.utime();
          cue.name = c.cue;
          lcm.publish(channels::kSimCue, &cue);
          continue;
        }
        const kitt::teach_command_t m =
            codec::makeCommand(c.command, c.primitive, c.params, ++sequence, bus.utime());
        lcm.publish(channels::kTeachCommand, &m);
      }
      // The phase's conditions are judged at sync points only, every kJudgePeriodUs of
      // simulated time (a sync point left over from before the phase started does not count).
      (void)bus.takeSyncPoint();
      grant(bus.commandUtime() + kJudgePeriodUs);
      const UntilSpec& u = phase.until;
      // A wait that is only a time span lets the sim run to its end without a stop per step.
      const bool time_only = u.sim_time && !u.command_taken && !u.controller_mode &&
                             !u.execution_finished && !u.demonstrations_primitive &&
                             !u.human_idle && !u.human_inactive;
      const int64_t t_end =
          time_only ? sim_t0 + static_cast<int64_t>(std::llround(*u.sim_time * 1e6)) : 0;
      bool sync_ok = false;
      bool at_sync = false;
      // At a sync point after a refinement demonstration the sim stays held until the learner
      // has answered it: the new version then reaches the controller at the same simulated time
      // in every run, whether or not the phase waits for it. (The demonstration follows the
      // command of its step, so it has arrived by the next sync point: the hold starts at a
      // fixed simulated time too.)
      const auto done = [&] {
        if (!sync_ok && !at_sync) at_sync = bus.takeSyncPoint();
        if (at_sync && bus.learnerPending() == 0) {
          at_sync = false;
          sync_ok = bus.syncHolds(u, sequence);
          if (!sync_ok) grant(std::max(bus.commandUtime() + kJudgePeriodUs, t_end));
        }
        return sync_ok && bus.asyncHolds(u, sequence);
      };
      if (!waitFor(done, phase.timeout, label, error)) {
        return fail(error);
      }
      std::printf("[%s] %d/%d %-40s done in %6.1f s wall, %6.1f s %s\n", scenario.name.c_str(),
                  phase_number, phase_total, label.c_str(), secondsSince(phase_t0),
                  static_cast<double>(bus.utime() - sim_t0) * 1e-6,
                  lockstep ? "simulated" : "robot time");
      std::fflush(stdout);
    }
  }
  result.sim_s = static_cast<double>(bus.utime() - robot_t0) * 1e-6;
  const std::vector<ChildExit> exits = group.stopAll(5.0, {"kitt-logger"});
  endRecording();
  if (!result.error.empty()) {
    result.wall_s = secondsSince(t0);
    return result;
  }
  for (const ChildExit& e : exits) {
    // SIGTERM is how the session stops them; anything else is a failure.
    if (e.signal != 0 && e.signal != SIGTERM) {
      result.error = e.describe() + " while stopping";
      result.wall_s = secondsSince(t0);
      return result;
    }
    if (e.signal == 0 && e.exit_code != 0) {
      result.error = e.describe() + " while stopping";
      result.wall_s = secondsSince(t0);
      return result;
    }
  }
  result.ok = true;
  result.wall_s = secondsSince(t0);
  return result;
}

}  // namespace kitt::tools
