#pragma once
/// @file
/// `kitt-teach run SCRIPT`: a file of operator steps, one a line, run in order; the first step
/// that fails ends the run. A step is
///   - a command with the words of the command line (`teach`, `record start ee`, `fit ee`,
///     `execute ee`, `stop`, `home`, `set fi=5`, `status`, `primitives`, ...), sent and resent
///     until its replies come or --timeout passes, like kitt-teach COMMAND;
///   - a wait on an event, each with a timeout (wall clock, s; default --timeout):
///       wait primitive NAME vN [timeout S]  until version N (or newer) of NAME is published
///                                           (PRIMITIVE, or LEARNER_STATUS lists it)
///       wait mode MODE [timeout S]          until TTC_STATUS shows MODE (IDLE, TEACH, EXECUTE,
///                                           HOME, HELD, ...)
///       wait rest [timeout S]               until the arm is at rest: every measured joint
///                                           speed (LWR_STATUS) below kRestSpeed for kRestTime
///                                           of robot time
///       wait time S [timeout T]             until S s of robot time (LWR_STATUS utime) passed
///                                           (e.g. while the operator guides the arm); the
///                                           default timeout is S + --timeout
/// `#` starts a comment; blank lines are skipped. The whole file is parsed before anything is
/// sent: every bad line is reported with its number and nothing runs (exit 2).
///
/// Exit codes as the single commands: 0 every step done, 2 usage (bad script), 3 a command was
/// refused, 4 no reply in time or a wait's timeout passed. The failing step is named with its
/// line: "SCRIPT:LINE: STEP: failed (exit N): what failed"; then STOP is sent, so that a failed
/// script never leaves the arm moving.
///
/// RT-safe: no (tool code).

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "teach.hpp"

namespace kitt::teach {

class TeachNode;

/// Joint speed below which the arm counts as at rest, rad/s (an LWR at rest measures a few
/// mrad/s of noise; a guided arm moves at 0.1 rad/s or more).
inline constexpr double kRestSpeed = 0.01;
/// How long the speeds must stay below kRestSpeed, s of robot time.
inline constexpr double kRestTime = 0.2;

/// One step of a script.
struct ScriptStep {
  enum class Kind { kCommand, kWaitPrimitive, kWaitMode, kWaitRest, kWaitTime };
  Kind kind = Kind::kCommand;
  int line = 0;          ///< 1-based line number in the file
  std::string text;      ///< the step as written (without comment and surrounding blanks)
  Request request;       ///< kCommand
  std::string name;      ///< kWaitPrimitive: the primitive
  int version = 0;       ///< kWaitPrimitive: the version (>= 1)
  int8_t mode = 0;       ///< kWaitMode: a ttc_status_t MODE_* constant
  double duration_s = 0.0;  ///< kWaitTime: robot time to let pass, s
  double timeout_s = 0.0;   ///< waits: wall-clock timeout, s
};

/// A parsed script: its steps, or the errors ("line N: `TEXT`: why"), one per bad line.
struct Script {
  std::vector<ScriptStep> steps;
  std::vector<std::string> errors;
};

/// Parses the text of a script; waits without `timeout` get @p default_timeout_s. `session` and
/// `run` are not steps.
Script parseScript(const std::string& text, double default_timeout_s);

/// Progress of a wait, carried between checks (robot times, µs; -1: not yet).
struct WaitProgress {
  int64_t start_utime = -1;  ///< the first LWR_STATUS utime seen while waiting
  int64_t rest_since = -1;   ///< utime since which every joint speed is below kRestSpeed
};

/// True when the event @p step waits for has come, given what the tool heard on the bus.
/// Pure; @p progress carries the robot-time bookkeeping of `wait rest` and `wait time`.
bool waitDone(const ScriptStep& step, const BusSnapshot& bus, WaitProgress& progress);

/// Runs @p script on @p node, each command with @p timeout_s; prints each step and its outcome
/// to @p out, the failure to @p err, naming @p script_name and the line. Returns the exit code.
int runScript(TeachNode& node, const Script& script, const std::string& script_name,
              double timeout_s, std::FILE* out, std::FILE* err);

}  // namespace kitt::teach
