#pragma once
/// @file
/// TEACH_REPLY on the receivers' side: which commands are the same command (a resend), and the
/// replies already sent, so that a resend is answered again with the same reply and never acted
/// on twice (lcmtypes/teach_reply_t.lcm).
///
/// A command is identified by its sequence and its content: command, primitive, parameter names
/// and values (bit for bit; not utime, which a sender may refresh on a resend). The same sequence
/// with other content is a new command (another sender that picked the same number).
///
/// RT-safe: no (strings and vectors are copied); receivers use it in their TEACH_COMMAND
/// handler, outside any control step.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"

namespace kitt::codec {

/// True when @p a and @p b are the same command (see the file comment).
bool sameCommand(const kitt::teach_command_t& a, const kitt::teach_command_t& b);

/// A TEACH_COMMAND as a sender (kitt-teach, kitt-console, kitt-session) publishes it: @p params
/// as name/value pairs, in order (SI units, as lcmtypes/teach_command_t.lcm lists them).
kitt::teach_command_t makeCommand(int8_t command, const std::string& primitive,
                                  const std::vector<std::pair<std::string, double>>& params,
                                  int32_t sequence, int64_t utime);

/// A reply of @p receiver to @p command.
kitt::teach_reply_t makeReply(const kitt::teach_command_t& command, const std::string& receiver,
                              int8_t result, const std::string& reason, int64_t utime,
                              const std::vector<std::string>& params = {});

/// The last replies a receiver sent, with the commands they answer.
class ReplyLog {
 public:
  /// Keeps the replies to the last @p capacity distinct commands (>= 1).
  explicit ReplyLog(size_t capacity = 64);

  /// The reply already sent to @p command (a resend), or null.
  const kitt::teach_reply_t* find(const kitt::teach_command_t& command) const;

  /// Remember @p reply to @p command (the oldest entry goes when full).
  void add(const kitt::teach_command_t& command, const kitt::teach_reply_t& reply);

  size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    kitt::teach_command_t command;
    kitt::teach_reply_t reply;
  };
  size_t capacity_;
  std::deque<Entry> entries_;
};

}  // namespace kitt::codec
