#include "kitt/codec/teach_reply.hpp"

#include <algorithm>
#include <cstring>

namespace kitt::codec {

namespace {

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

bool sameCommand(const kitt::teach_command_t& a, const kitt::teach_command_t& b) {
  if (a.sequence != b.sequence || a.command != b.command || a.primitive != b.primitive ||
      a.num_params != b.num_params || a.param_names != b.param_names ||
      a.param_values.size() != b.param_values.size()) {
    return false;
  }
  return std::equal(a.param_values.begin(), a.param_values.end(), b.param_values.begin(),
                    sameBits);
}

kitt::teach_command_t makeCommand(int8_t command, const std::string& primitive,
                                  const std::vector<std::pair<std::string, double>>& params,
                                  int32_t sequence, int64_t utime) {
  kitt::teach_command_t msg;
  msg.utime = utime;
  msg.sequence = sequence;
  msg.command = command;
  msg.primitive = primitive;
  msg.num_params = static_cast<int32_t>(params.size());
  for (const auto& [name, value] : params) {
    msg.param_names.push_back(name);
    msg.param_values.push_back(value);
  }
  return msg;
}

kitt::teach_reply_t makeReply(const kitt::teach_command_t& command, const std::string& receiver,
                              int8_t result, const std::string& reason, int64_t utime,
                              const std::vector<std::string>& params) {
  kitt::teach_reply_t r;
  r.utime = utime;
  r.sequence = command.sequence;
  r.command = command.command;
  r.receiver = receiver;
  r.result = result;
  r.reason = reason;
  r.num_params = static_cast<int32_t>(params.size());
  r.params = params;
  return r;
}

ReplyLog::ReplyLog(size_t capacity) : capacity_(std::max<size_t>(capacity, 1)) {}

const kitt::teach_reply_t* ReplyLog::find(const kitt::teach_command_t& command) const {
  for (auto it = entries_.rbegin(); it != entries_.rend(); ++it) {
    if (sameCommand(it->command, command)) return &it->reply;
  }
  return nullptr;
}

void ReplyLog::add(const kitt::teach_command_t& command, const kitt::teach_reply_t& reply) {
  if (entries_.size() >= capacity_) entries_.pop_front();
  entries_.push_back(Entry{command, reply});
}

}  // namespace kitt::codec
