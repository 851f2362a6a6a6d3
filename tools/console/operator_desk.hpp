#pragma once
/// @file
/// The console's operator panel without I/O: a browser's command (kitt-teach's words, e.g.
/// "record start ee", "set fi=5 fs=15") → a TEACH_COMMAND, checked before it is sent (the words
/// by kitt-teach's parser, the parameters against core/operator_params), sent and resent (same
/// sequence and content) every resend period until every receiver meant has answered on
/// TEACH_REPLY or the timeout; the outcome as kitt-teach decides it (teach.hpp), as JSON for the
/// browser.
///
/// Threads: one (the console's streamer thread). Time: wall seconds for the resends and the
/// timeout (a person's patience), the robot's utime (µs) only as the command's informational
/// utime. RT-safe: no (tool code).

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"
#include "teach.hpp"

namespace kitt::console {

struct DeskConfig {
  double timeout_s = 2.0;  ///< no reply from a receiver within this: "no_reply"
  double resend_s = 0.2;   ///< resend period until every receiver answered
  size_t max_pending = 32; ///< commands in flight at most (more: refused by the console)
};

/// The "reply" messages to the browser (field "type": "reply"): "id" (the browser's), "text"
/// (the command's words), "status": "sent" (on the bus, waiting), "taken", "refused" (a
/// receiver refused; "message" has its reason), "no_reply" (timeout), "invalid" (not sent: bad
/// words or a parameter out of its limits; "message" says why); "sequence" of the
/// TEACH_COMMAND; "replies": [{receiver, result, reason}] as received.
class OperatorDesk {
 public:
  /// @param first_sequence the sequence of the first command (then +1 per command).
  OperatorDesk(int32_t first_sequence, DeskConfig config = {});

  /// Takes a browser's message {"id": any, "command": "WORDS"} at wall time @p now_s. Returns
  /// the reply to show at once ("sent" or "invalid"); a "sent" command is published by the
  /// next poll(). @p message must be an object with a string "command" (the node counts other
  /// messages as garbage and does not call this).
  nlohmann::json submit(const nlohmann::json& message, double now_s);

  /// A TEACH_REPLY from the bus (replies to no command in flight are ignored).
  void onReply(const kitt::teach_reply_t& reply);

  /// At wall time @p now_s: appends to @p to_send the commands to publish now (first sends and
  /// resends; @p robot_utime µs is the utime of a first send) and returns the replies of the
  /// commands that finished (taken, refused, no_reply).
  std::vector<nlohmann::json> poll(double now_s, int64_t robot_utime,
                                   std::vector<kitt::teach_command_t>& to_send);

  /// Commands in flight.
  size_t pending() const { return pending_.size(); }
  /// Commands refused by the console before sending (bad words, limits, too many in flight).
  int64_t invalid() const { return invalid_; }
  /// TEACH_COMMAND messages handed out by poll() (first sends and resends).
  int64_t published() const { return published_; }

 private:
  struct Pending {
    nlohmann::json id;
    teach::Request request;
    kitt::teach_command_t message;
    std::vector<kitt::teach_reply_t> replies;
    double deadline_s = 0.0;
    double next_send_s = 0.0;
    int sends = 0;
  };
  nlohmann::json invalid(const nlohmann::json& id, const std::string& text,
                         const std::string& why);

  DeskConfig config_;
  int32_t next_sequence_;
  std::vector<Pending> pending_;
  int64_t invalid_ = 0;
  int64_t published_ = 0;
};

/// The parameters the panel offers with their limits (core/operator_params), for the page:
/// [{name, receiver, min, max (null: none), unit, what, limit}].
nlohmann::json operatorParamsJson();

/// "" when every parameter of @p request with an entry in core/operator_params is within its
/// limits (and fs >= fi when both are given), otherwise why not.
std::string checkParams(const teach::Request& request);

}  // namespace kitt::console
