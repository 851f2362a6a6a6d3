#pragma once
/// @file
/// A teaching session: a scenario file names the processes' arguments and a list of phases; each
/// phase sends TEACH_COMMANDs and waits, with a deadline, for conditions observed on the bus.
///
/// Scenario file (YAML):
///
///   name: ee-refine
///   description: one line
///   sim: [--scenario, scenarios/sim/ee-refine.yaml]      # extra arguments of each process
///   controller: []
///   learner: []
///   phases:
///     - name: execute with correction
///       repeat: 3                                   # optional, default 1
///       send:                                       # TEACH_COMMANDs, in order
///         - {command: SET_PARAMS, params: {fi: 5, fs: 15}}
///         - {command: EXECUTE, primitive: ee}
///       until:                                      # all must hold; checked as messages arrive
///         execution_finished: true                  # TTC_STATUS mode left EXECUTE
///         primitive_version: {name: ee, increase: 1}
///       timeout: 120                                # wall-clock seconds (a deadline only)
///
/// Time: the session runs kitt-sim in gated lockstep (`--lockstep --gate`, sim_gate_t.lcm) and
/// lets it run 10 ms of simulated time at a time. A phase's conditions on the controller and the
/// sim are judged right after the command answering the status where the gate stopped the sim
/// (a sync point: what they published before it has been seen, nothing after it exists yet);
/// the conditions on the
/// learner are awaited with the sim held. So every command goes out at the same simulated time
/// in every run, and two runs of the same scenarios give the same messages
/// (tests/integration/session/reproducible_test.cpp). A phase that waits only for sim_time lets
/// the sim run to its end in one grant.
///
/// Conditions: sim_time (s of simulated time since the phase started), command_taken
/// (controller and/or learner echoed the last sequence sent: "controller", "learner", "both"),
/// controller_mode (IDLE, TEACH, WAIT_GRASP, WAIT_RELEASE, EXECUTE, HOME, IMPEDANCE),
/// execution_finished, primitive_version ({name, at_least} or {name, increase}; name
/// "null_space": the newest of all primitives other than "ee"),
/// demonstrations ({primitive, count}: DEMONSTRATION messages since the phase started),
/// human_idle (SIM_WORLD's human became inactive after being active in this phase),
/// human_inactive (SIM_WORLD's human is inactive now).
/// Relative paths in process arguments are taken from the project's source directory.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "kitt/harness/bus_relay.hpp"

namespace kitt::tools {

/// One TEACH_COMMAND to send.
struct CommandSpec {
  int8_t command = 0;
  std::string primitive;
  std::vector<std::pair<std::string, double>> params;
};

/// What a phase waits for (unset members are not checked).
struct UntilSpec {
  std::optional<double> sim_time;
  std::optional<std::string> command_taken;
  std::optional<int8_t> controller_mode;
  bool execution_finished = false;
  std::optional<std::string> version_name;
  int version_at_least = 0;
  int version_increase = 0;
  std::optional<std::string> demonstrations_primitive;
  int demonstrations_count = 0;
  bool human_idle = false;
  bool human_inactive = false;
};

struct PhaseSpec {
  std::string name;
  int repeat = 1;
  std::vector<CommandSpec> send;
  UntilSpec until;
  double timeout = 60.0;
};

struct ScenarioSpec {
  std::string name;
  std::string description;
  std::string path;
  std::map<std::string, std::vector<std::string>> process_args;  ///< sim, controller, learner
  std::vector<PhaseSpec> phases;
};

/// Parse a scenario file. @throws core::ConfigError naming the file, the key and the problem.
ScenarioSpec loadScenario(const std::string& path);

/// Name of a teach_command_t command constant ("EXECUTE" -> 4); -1 if unknown.
int8_t commandFromName(const std::string& name);
/// Value of a ttc_status_t MODE_* constant ("EXECUTE" -> 4); -1 if unknown.
int8_t modeFromName(const std::string& name);

/// Where and how a session runs.
struct SessionOptions {
  std::string data_dir;  ///< where relative file arguments of the scenarios are (data_dir.hpp)
  std::string bin_dir;     ///< kitt-sim, kitt-controller, kitt-learner
  std::string run_dir;     ///< logs/<run>/: one LCM log and process logs per scenario
  std::string store_dir;   ///< the learner's store, shared by the scenarios of one run
  std::string lcm_url;     ///< the bus (udpm)
  bool logger = true;      ///< record an LCM log (kitt-logger, or the relay's recording)
  /// The bus when it is kitt-session's relay (--relay; lcm_url is then its URL): the relay
  /// records the log itself (BusRelay::startRecording) instead of a kitt-logger process.
  harness::BusRelay* relay = nullptr;
  /// Clients of the relay besides this process that stay for the whole session (kitt-console):
  /// a scenario's recording ends once only they and this process are still connected.
  int relay_watchers = 0;
};

/// Result of one scenario.
struct ScenarioResult {
  bool ok = false;
  std::string error;     ///< why it failed
  std::string log_path;  ///< the LCM log
  double wall_s = 0.0;
  double sim_s = 0.0;
};

/// Run one scenario: start the processes, run its phases, stop everything cleanly (also on
/// failure). Prints one progress line per phase. Never throws for run-time failures (they go to
/// the result); throws for setup errors.
ScenarioResult runScenario(const ScenarioSpec& scenario, const SessionOptions& options);

}  // namespace kitt::tools
