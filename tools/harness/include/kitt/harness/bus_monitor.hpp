#pragma once
/// @file
/// A bus monitor for tests and tools: what kitt's processes publish, as the last message of
/// each kind and every PRIMITIVE, DEMONSTRATION and learner event; and polling the bus against a
/// deadline (never a sleep as synchronisation). Not real-time.

#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "kitt/demonstration_t.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::harness {

/// What a test or tool sees on the bus: the last message of each kind and a few derived facts.
/// Subscribes on construction (to the channels in @p channels); handle it with waitFor().
class BusMonitor {
 public:
  enum Channel : unsigned {
    kStatus = 1u << 0,        ///< LWR_STATUS (1 kHz)
    kCommand = 1u << 1,       ///< LWR_COMMAND (1 kHz)
    kTtc = 1u << 2,           ///< TTC_STATUS
    kFriState = 1u << 3,      ///< LWR_FRI_STATE
    kLearner = 1u << 4,       ///< LEARNER_STATUS
    kPrimitives = 1u << 5,    ///< PRIMITIVE
    kDemonstrations = 1u << 6,  ///< DEMONSTRATION
    kAll = 0x7f,
  };
  explicit BusMonitor(lcm::LCM& lcm, unsigned channels = kAll);

  kitt::lwr_status_t status{};  ///< last LWR_STATUS
  int64_t statuses = 0;
  kitt::lwr_command_t command{};  ///< last LWR_COMMAND
  int64_t commands = 0;
  kitt::ttc_status_t ttc{};  ///< last TTC_STATUS
  int64_t ttcs = 0;
  kitt::lwr_fri_state_t fri_state{};  ///< last LWR_FRI_STATE
  int64_t fri_states = 0;
  kitt::learner_status_t learner{};  ///< last LEARNER_STATUS
  int64_t learner_statuses = 0;
  std::vector<kitt::primitive_t> primitives;  ///< every PRIMITIVE, in order
  std::vector<std::string> learner_events;    ///< every non-empty LEARNER_STATUS event
  std::vector<kitt::demonstration_t> demonstrations;  ///< every DEMONSTRATION, in order
  int64_t undecodable = 0;  ///< messages of the watched channels this monitor could not decode

  /// When set, messages for which it returns true are not looked at (e.g. injected garbage).
  std::function<bool(const void* data, size_t size)> ignore;
  /// Called for every decoded LWR_STATUS / LWR_COMMAND (after the fields above are updated).
  std::function<void(const kitt::lwr_status_t&)> on_status;
  std::function<void(const kitt::lwr_command_t&)> on_command;
  /// Called for every decoded TTC_STATUS / LWR_FRI_STATE (after the fields above are updated).
  std::function<void(const kitt::ttc_status_t&)> on_ttc;
  std::function<void(const kitt::lwr_fri_state_t&)> on_fri_state;
  /// Called for every decoded LEARNER_STATUS / PRIMITIVE / DEMONSTRATION (after the fields above
  /// are updated).
  std::function<void(const kitt::learner_status_t&)> on_learner;
  std::function<void(const kitt::primitive_t&)> on_primitive;
  std::function<void(const kitt::demonstration_t&)> on_demonstration;

  /// Highest version of @p name seen on PRIMITIVE (0: none).
  int primitiveVersion(const std::string& name) const;
  /// Version and queue length of @p name in the last LEARNER_STATUS (0 when absent).
  int learnerVersion(const std::string& name) const;
  int learnerQueue(const std::string& name) const;
  /// True when some LEARNER_STATUS event contains @p text.
  bool learnerSaid(const std::string& text) const;
  /// What was seen, in a few lines (for failure messages).
  std::string summary() const;

 private:
  bool ignored(const lcm::ReceiveBuffer* rbuf) const;
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onFriState(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onLearner(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string&);
  void onDemonstration(const lcm::ReceiveBuffer* rbuf, const std::string&);
};

/// Handles @p lcm (5 ms waits) until @p done() holds or @p timeout_s of wall time pass; also
/// stops early when @p abort() holds (e.g. a child died). @p each runs once per iteration
/// (e.g. a traffic injector). Returns done().
bool waitFor(lcm::LCM& lcm, const std::function<bool()>& done, double timeout_s,
             const std::function<bool()>& abort = {}, const std::function<void()>& each = {});

}  // namespace kitt::harness
