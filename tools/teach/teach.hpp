#pragma once
/// @file
/// kitt-teach's logic without I/O: an operator's words → a request (a TEACH_COMMAND or a query
/// of the bus), the receivers that must answer it, and the replies (TEACH_REPLY) or the bus
/// snapshot → what to print and the exit code. teach_node.hpp does the LCM side.
///
/// Exit codes: kExitTaken 0 (every receiver meant took it), kExitUsage 2, kExitRefused 3 (a
/// receiver refused; its reason names what), kExitNoReply 4 (no reply from a receiver in time).
///
/// RT-safe: no (tool code).

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::teach {

inline constexpr int kExitTaken = 0;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitRefused = 3;
inline constexpr int kExitNoReply = 4;

/// What the operator asked for.
struct Request {
  enum class Kind { kCommand, kStatus, kPrimitives };
  Kind kind = Kind::kCommand;
  int8_t command = 0;      ///< teach_command_t constant (kCommand)
  std::string primitive;   ///< "ee", a link name, or empty
  std::vector<std::pair<std::string, double>> params;  ///< SET_PARAMS / EXECUTE options, SI
  /// Receivers that answer it ("controller", "learner").
  std::vector<std::string> receivers;
  /// The command as the operator's words (for messages), e.g. "execute no_such_primitive".
  std::string text;
};

/// The result of parsing the operator's words.
struct Parsed {
  std::optional<Request> request;  ///< empty on a usage error
  std::string error;               ///< why the words are not a command
};

/// TTC_STATUS mode name ("IDLE", "EXECUTE", "HELD", ...; "unknown" out of range).
const char* modeName(int8_t mode);

/// The commands and their words, for --help.
const char* commandHelp();

/// The blank-separated words of @p line.
std::vector<std::string> splitWords(const std::string& line);

/// Parses @p words (the words after the options): status, primitives, teach,
/// record start|stop NAME, fit NAME, execute NAME [OPTION=VALUE...], stop, home, clear,
/// set NAME=VALUE..., reset NAME. Values are numbers (strtod, whole word).
Parsed parseCommand(const std::vector<std::string>& words);

/// The TEACH_COMMAND of a kCommand @p request, with @p sequence and @p utime (µs, the sender's
/// latest LWR_STATUS). Every resend of the command is this same message.
kitt::teach_command_t commandMessage(const Request& request, int32_t sequence, int64_t utime);

/// True when @p reply answers the command sent with @p sequence and @p command.
bool answers(const kitt::teach_reply_t& reply, int32_t sequence, int8_t command);

/// What to print and the exit code.
struct Outcome {
  int exit_code = kExitNoReply;
  std::string out;  ///< for stdout
  std::string err;  ///< for stderr
};

/// True when every receiver of @p request has answered (a reply in @p replies with its name).
bool complete(const Request& request, const std::vector<kitt::teach_reply_t>& replies);

/// The outcome of a command from the replies collected for it (the first reply of each receiver
/// counts) once complete() or the timeout (@p timeout_s, for the message) has come. SET_PARAMS:
/// taken when every name was set by some receiver and none refused; refused when a receiver
/// refused or every receiver answered and a name was set by none (unknown parameter).
Outcome decide(const Request& request, const std::vector<kitt::teach_reply_t>& replies,
               double timeout_s);

/// What the operator tool heard on the bus while it listened (`status`, `primitives`).
struct BusSnapshot {
  std::optional<kitt::ttc_status_t> controller;   ///< the last TTC_STATUS
  std::optional<kitt::learner_status_t> learner;  ///< the last periodic LEARNER_STATUS
  std::string learner_last_event;                 ///< the last non-empty event text
  std::optional<kitt::lwr_fri_state_t> fri;       ///< the last LWR_FRI_STATE
  bool simulator = false;                         ///< SIM_WORLD heard (kitt-sim runs)
  int64_t statuses = 0;                           ///< LWR_STATUS messages heard
  int64_t status_utime = 0;                       ///< the last one's utime, µs
  double joint_speed = -1.0;  ///< the last one's largest measured joint speed, rad/s (-1: none)
  std::vector<kitt::primitive_t> primitives;      ///< PRIMITIVE messages heard (newest last)
};

/// True when `status` has heard every process it reports on (controller, learner, driver or
/// simulator): it may stop listening.
bool statusComplete(const BusSnapshot& bus);

/// `status`: who is alive and how. Exit 0 when anything was heard, kExitNoReply otherwise.
Outcome describeStatus(const BusSnapshot& bus, double listened_s);

/// `primitives`: names, versions, demonstrations, queue and errors from LEARNER_STATUS; states
/// and durations for the versions heard on PRIMITIVE. kExitNoReply without a LEARNER_STATUS.
Outcome describePrimitives(const BusSnapshot& bus, double listened_s);

}  // namespace kitt::teach
