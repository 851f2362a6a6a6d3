#pragma once
/// @file
/// TeachNode: kitt-teach's LCM side. Sends one TEACH_COMMAND and resends it (same sequence and
/// content: the receivers answer a resend with the same reply and do not act twice) every
/// resend period until every receiver meant has answered on TEACH_REPLY or the deadline passes;
/// listens to the status channels for `status` and `primitives`. Waits are deadline-based
/// (lcm handleTimeout up to the next resend or the deadline), never a sleep. The command's utime
/// is the last LWR_STATUS utime heard (0 before one).
///
/// RT-safe: no (tool code).

#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/lwr_status_t.hpp"
#include "teach.hpp"

namespace kitt::teach {

/// A sequence number for a new command: from the wall clock (ms) and the process id, so that two
/// invocations of kitt-teach do not pick the same one.
int32_t newSequence();

class TeachNode {
 public:
  /// Subscribes on @p lcm (which must outlive the node); @p arm: the arm's channels.
  explicit TeachNode(lcm::LCM& lcm, const channels::ArmChannels& arm = channels::ArmChannels{});
  ~TeachNode();
  TeachNode(const TeachNode&) = delete;
  TeachNode& operator=(const TeachNode&) = delete;

  /// Runs @p request: a command (sent with @p sequence, resent every @p resend_s until complete
  /// or @p timeout_s) or a query (listens until it heard everything or @p timeout_s).
  Outcome run(const Request& request, int32_t sequence, double timeout_s, double resend_s = 0.2);

  /// Handles the bus until @p done() is true (checked after each message) or @p timeout_s
  /// passed; returns done().
  bool waitFor(const std::function<bool()>& done, double timeout_s);
  /// Handles the messages already received, without waiting.
  void poll();
  /// The bus's file descriptor (readable when a message waits), for a select() loop.
  int fileno() { return lcm_.getFileno(); }
  /// Commands published by the last run() (the first send and the resends).
  int sent() const { return sent_; }
  const BusSnapshot& bus() const { return bus_; }

 private:
  void onReply(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onLearner(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onFri(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onWorld(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

  lcm::LCM& lcm_;
  std::vector<lcm::Subscription*> subs_;
  BusSnapshot bus_;
  kitt::lwr_status_t status_msg_;
  std::vector<kitt::teach_reply_t> replies_;  ///< replies to the command being sent
  int32_t sequence_ = 0;
  int8_t command_ = 0;
  int sent_ = 0;
};

}  // namespace kitt::teach
