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
///         - {cue: grasp}                            # SIM_CUE: arms the sim's `cue: grasp`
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
///
/// The robot (SessionOptions::robot): kitt-sim in gated lockstep (the default, above), or the FRI
/// path: kitt-fri with kitt-sim --fri as the KRC and arm (paced by the wall clock), or a kitt-fri
/// already on the bus (a real robot). Then time is the robot's, run at its own pace: commands go
/// out at the wall-clock time a condition was seen, so two runs differ in timing, and
/// SIM_WORLD does not exist: a scenario with human_idle or human_inactive is refused naming the
/// phase (its simulated human, the sim's --scenario, still pushes through kitt-sim --fri).

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "kitt/harness/bus_relay.hpp"

namespace kitt::tools {

/// One TEACH_COMMAND to send.
struct CommandSpec {
  /// A cue for the simulated human ({cue: NAME}, SIM_CUE) instead of a command when not empty.
  std::string cue;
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
/// Which robot the session drives.
enum class SessionRobot {
  kSim,      ///< kitt-sim --lockstep --gate (the reproducible session)
  kFriSim,   ///< kitt-fri + kitt-sim --fri toward it (the FRI path, simulated KRC and arm)
  kAttach,   ///< neither: a kitt-fri (on the robot) already publishes on the bus
};
/// "sim", "fri-sim", "attach".
const char* toString(SessionRobot robot);

/// Why @p scenario cannot run on @p robot ("" when it can): without the lockstep sim there is
/// no SIM_WORLD and no simulated human, so a phase waiting on human_idle or human_inactive, or
/// sending a cue, is refused, named.
std::string robotRefusal(const ScenarioSpec& scenario, SessionRobot robot);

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
  SessionRobot robot = SessionRobot::kSim;
  int fri_port = 49938;  ///< kFriSim: kitt-fri's UDP port on 127.0.0.1
  /// kFriSim: the FRI cycle of kitt-sim --fri, s. 4 ms, not the LWR's usual 1 ms: none of the
  /// processes runs under SCHED_FIFO here, and the KRC falls back to monitor mode after 5 cycles
  /// without an answer, which a loaded 2-core machine reaches by scheduling alone at 1 ms (seen:
  /// 3 fallbacks and 8 % of the cycles missed in a 63 s session beside builds).
  double fri_cycle = 0.004;
  /// "ideal" or "realistic": kitt-sim --sensing, replacing each scenario's sensing block;
  /// empty: the blocks as written.
  std::string sensing{};
  /// kitt-learner --raw: the HMM's own refinement (no reference splice, no end anchor) on a
  /// store without parameters yet (learner/README.md, "Raw refinement").
  bool raw_refinement = false;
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
