#pragma once
/// @file
/// ControllerNode: the LCM edge of kitt-controller. Subscribes LWR_STATUS, PRIMITIVE and
/// TEACH_COMMAND; publishes one LWR_COMMAND per LWR_STATUS (utime echoed), TTC_STATUS (every
/// status_decimation steps), DEMONSTRATION (after a recording or a corrected execution) and
/// TEACH_REPLY (receiver "controller": one reply per command, every command but the learner's
/// FIT and RESET; a resend gets the same reply again and is not acted on twice:
/// kitt/codec/teach_reply.hpp). Primitives after a (re)start: PRIMITIVE_REQUEST when the node is
/// built and whenever LEARNER_STATUS lists a version newer than the one it has (at most once per
/// second of robot time; versions it rejected are not asked for again); the learner
/// republishes its newest versions.
///
/// Real-time contract:
///  1. Clock owner: the status source (kitt-sim or kitt-fri). The node is event driven: each
///     LWR_STATUS runs one controller step (controller.hpp), whose clock is the status utime;
///     the node never reads a clock for control, only to measure the step (steady clock around
///     the call).
///  2. Period: 1 ms (the FRI cycle); compute budget step_budget (default 200 µs, the step takes
///     a few µs); a step over budget is counted as an overrun and reported, never acted upon
///     (the command still goes out).
///  3. First cycle: the first valid status initialises the command to the measured position
///     (dt = 0), so the first command is the measured position.
///  4. Bad input: a status that fails decodeStatus (wrong sizes, NaN/Inf, utime < 0) is
///     answered with the last commanded position (hold), counted in rejected_inputs; 10 in a
///     row stop what runs (MODE_FAULT). Before any valid status there is nothing to hold and no
///     command is sent. A message that does not decode at all has no utime to echo: counted,
///     not answered.
///  5. Staleness: the driver/sim owns staleness (it holds when commands stop); a status older
///     than the last one is answered with dt = 0. A second copy of the status just answered
///     (same utime: a lockstep sim re-publishes its first status until someone answers) is
///     counted and not answered, so a session has exactly one command per status time however
///     early or late the controller started.
///  6. Forbidden in the step and in the status handler around it: allocation, locks, printing,
///     throwing (controller_node_test counts the handler's allocations over a corrected
///     execution, the status that publishes its DEMONSTRATION included). Handlers decode into
///     preallocated members (raw subscriptions) and never throw. DEMONSTRATION is encoded from
///     the points the step kept while recording (controller.hpp) into a message and a buffer
///     sized at construction for the longest recording. PRIMITIVE and TEACH_COMMAND handling
///     allocate: they run on the same thread between steps, rarely (not part of the step).
///  7. No RT scheduling is requested here (main could add mlockall/SCHED_FIFO on a robot PC).
///
/// Tests construct the node on an lcm::LCM("memq://") shared with the status source.

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "kitt/codec/teach_reply.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/gripper_command_t.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_impedance_command_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_request_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::controller {

/// Node statistics.
struct NodeStats {
  int64_t statuses = 0;
  int64_t duplicate_statuses = 0;  ///< copies of the status just answered, not answered again
  int64_t commands_published = 0;
  int64_t undecodable = 0;      ///< messages that failed LCM decoding (any channel)
  int64_t overruns = 0;
  int64_t max_step_ns = 0;
  int64_t last_step_ns = 0;
  int64_t demonstrations_published = 0;
  int64_t primitives_received = 0;
  int64_t commands_received = 0;
  int64_t repeated_commands = 0;  ///< resends of a command already answered (answered again)
  int64_t replies_published = 0;  ///< first replies (not counting the repeated ones)
  int64_t primitive_requests = 0; ///< PRIMITIVE_REQUESTs sent
  int64_t handler_errors = 0;   ///< exceptions caught in a non-RT handler (e.g. bad_alloc)
  int64_t commands_withheld = 0;  ///< statuses stepped but not answered (command_delay)
};

/// The node's set-up.
struct ControllerNodeConfig {
  /// The arm's channels (status in; command and impedance command out).
  channels::ArmChannels channels;
  /// Robot-clock seconds after the first status before the first command goes out, [0, 10]
  /// (drake-iiwa-driver ends itself on a command within 250 ms of its first status; kitt-fri's
  /// start guard ignores early commands instead). Statuses are stepped meanwhile.
  double command_delay = 0.0;
};

class ControllerNode {
 public:
  /// Subscribes on @p lcm. @p lcm and @p controller must outlive the node.
  /// @throws core::ConfigError for an invalid channel name or command delay.
  ControllerNode(lcm::LCM& lcm, Controller& controller,
                 const ControllerNodeConfig& config = ControllerNodeConfig{});
  ~ControllerNode();
  ControllerNode(const ControllerNode&) = delete;
  ControllerNode& operator=(const ControllerNode&) = delete;

  /// The receiver name in TEACH_REPLY.
  static constexpr const char* kReceiver = "controller";

  const NodeStats& stats() const { return stats_; }
  const ControllerOutput& lastOutput() const { return out_; }

 private:
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  bool answered(int64_t utime) const { return has_answered_ && utime == answered_utime_; }
  void onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onTeachCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onLearnerStatus(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void requestPrimitives(const std::string& reason);
  void publishStatus();
  void publishDemonstrations();
  template <typename Msg>
  void publish(const char* channel, const Msg& msg);

  lcm::LCM& lcm_;
  Controller& controller_;
  const int n_;
  lcm::Subscription* sub_status_ = nullptr;
  lcm::Subscription* sub_primitive_ = nullptr;
  lcm::Subscription* sub_command_ = nullptr;
  lcm::Subscription* sub_learner_ = nullptr;
  static constexpr int64_t kRequestPeriodUs = 1'000'000;
  int64_t last_request_utime_ = -1;             // robot clock of the last request (-1: none)
  std::map<std::string, int> rejected_versions_;  // newest version rejected, per primitive
  kitt::learner_status_t learner_msg_;

  kitt::lwr_status_t status_msg_;
  kitt::lwr_command_t command_msg_;
  kitt::gripper_command_t gripper_msg_;
  kitt::lwr_impedance_command_t impedance_msg_;
  channels::ArmChannels arm_;
  int64_t command_delay_us_ = 0;
  int64_t first_status_utime_ = -1;
  bool gripper_published_ = false;  // a GRIPPER_COMMAND was published
  int64_t gripper_utime_ = 0;       // utime of the last one, µs
  kitt::ttc_status_t ttc_msg_;
  kitt::primitive_t primitive_msg_;
  kitt::teach_command_t teach_msg_;
  codec::ReplyLog replies_;
  core::RobotStatus status_;
  ControllerOutput out_;
  std::vector<uint8_t> buffer_;
  kitt::demonstration_t demo_msg_;  // reused: room for the longest recording
  std::vector<DemonstrationView> demo_views_;
  int64_t decimation_count_ = 0;
  bool has_answered_ = false;
  int64_t answered_utime_ = 0;  // utime of the last status answered
  NodeStats stats_;
};

}  // namespace kitt::controller
