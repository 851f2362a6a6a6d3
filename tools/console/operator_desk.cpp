#include "operator_desk.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "kitt/core/operator_params.hpp"

namespace kitt::console {

using nlohmann::json;

namespace {

std::vector<std::string> splitWords(const std::string& text) {
  std::istringstream in(text);
  std::vector<std::string> words;
  std::string w;
  while (in >> w) words.push_back(w);
  return words;
}

const char* resultName(int8_t result) {
  switch (result) {
    case kitt::teach_reply_t::TAKEN: return "TAKEN";
    case kitt::teach_reply_t::REFUSED: return "REFUSED";
    case kitt::teach_reply_t::IGNORED: return "IGNORED";
    default: return "UNKNOWN";
  }
}

json replyJson(const json& id, const std::string& text, const char* status, int32_t sequence,
               const std::string& message) {
  return {{"type", "reply"}, {"id", id},           {"text", text},
          {"status", status}, {"sequence", sequence}, {"message", message},
          {"replies", json::array()}};
}

std::string trimmed(std::string s) {
  while (!s.empty() && s.back() == '\n') s.pop_back();
  return s;
}

}  // namespace

json operatorParamsJson() {
  json out = json::array();
  for (const core::OperatorParam& p : core::operatorParams()) {
    out.push_back({{"name", p.name},
                   {"receiver", p.receiver},
                   {"min", p.min},
                   {"max", std::isinf(p.max) ? json(nullptr) : json(p.max)},
                   {"unit", p.unit},
                   {"what", p.what},
                   {"limit", core::operatorParamLimit(p)}});
  }
  return out;
}

std::string checkParams(const teach::Request& request) {
  const double* fi = nullptr;
  const double* fs = nullptr;
  for (const auto& [name, value] : request.params) {
    const std::string why = core::checkOperatorParam(name, value);
    if (!why.empty()) return why;
    if (name == "fi") fi = &value;
    if (name == "fs") fs = &value;
  }
  if (fi != nullptr && fs != nullptr && *fs < *fi) {
    std::ostringstream s;
    s << "fs = " << *fs << " is below fi = " << *fi << ": expected fs >= fi";
    return s.str();
  }
  return "";
}

OperatorDesk::OperatorDesk(int32_t first_sequence, DeskConfig config)
    : config_(config), next_sequence_(first_sequence) {}

json OperatorDesk::invalid(const json& id, const std::string& text, const std::string& why) {
  ++invalid_;
  return replyJson(id, text, "invalid", 0, why);
}

json OperatorDesk::submit(const json& message, double now_s) {
  const json id = message.contains("id") ? message["id"] : json(nullptr);
  const std::string text = message.value("command", std::string());
  std::vector<std::string> words = splitWords(text);
  // The page's buttons say STOP and HOME; the parser's words are lower case.
  if (!words.empty()) {
    std::transform(words[0].begin(), words[0].end(), words[0].begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  }
  const teach::Parsed parsed = teach::parseCommand(words);
  if (!parsed.request) return invalid(id, text, parsed.error);
  const teach::Request& request = *parsed.request;
  if (request.kind != teach::Request::Kind::kCommand) {
    return invalid(id, text, "'" + text + "' is a query of kitt-teach, not a command");
  }
  const std::string why = checkParams(request);
  if (!why.empty()) return invalid(id, text, why + "; not sent");
  if (pending_.size() >= config_.max_pending) {
    return invalid(id, text, "too many commands waiting for replies (" +
                                 std::to_string(pending_.size()) + "); not sent");
  }
  Pending p;
  p.id = id;
  p.request = request;
  p.request.text = text;  // as the browser wrote it
  p.message = teach::commandMessage(request, next_sequence_++, 0);
  p.deadline_s = now_s + config_.timeout_s;
  p.next_send_s = now_s;
  pending_.push_back(std::move(p));
  const Pending& added = pending_.back();
  return replyJson(id, text, "sent", added.message.sequence, "");
}

void OperatorDesk::onReply(const kitt::teach_reply_t& reply) {
  for (Pending& p : pending_) {
    if (teach::answers(reply, p.message.sequence, p.message.command)) {
      p.replies.push_back(reply);
      return;
    }
  }
}

std::vector<json> OperatorDesk::poll(double now_s, int64_t robot_utime,
                                      std::vector<kitt::teach_command_t>& to_send) {
  std::vector<json> finished;
  for (auto it = pending_.begin(); it != pending_.end();) {
    Pending& p = *it;
    const bool done = teach::complete(p.request, p.replies);
    if (done || now_s >= p.deadline_s) {
      const teach::Outcome o = teach::decide(p.request, p.replies, config_.timeout_s);
      const char* status = o.exit_code == teach::kExitTaken     ? "taken"
                           : o.exit_code == teach::kExitRefused ? "refused"
                                                                : "no_reply";
      json r = replyJson(p.id, p.request.text, status, p.message.sequence,
                         trimmed(o.out + o.err));
      for (const kitt::teach_reply_t& x : p.replies) {
        r["replies"].push_back(
            {{"receiver", x.receiver}, {"result", resultName(x.result)}, {"reason", x.reason}});
      }
      r["sends"] = p.sends;
      finished.push_back(std::move(r));
      it = pending_.erase(it);
      continue;
    }
    if (now_s >= p.next_send_s) {
      if (p.sends == 0) p.message.utime = robot_utime;  // resends are identical copies
      to_send.push_back(p.message);
      ++p.sends;
      ++published_;
      p.next_send_s = now_s + config_.resend_s;
    }
    ++it;
  }
  return finished;
}

}  // namespace kitt::console
