#pragma once
/// @file
/// LearnerNode: the LCM edge of kitt-learner.
///
/// Real-time contract: the learner is not real-time. The clock owner is main(), which calls
/// lcm.handleTimeout() and poll(utime) in a loop; poll() takes the time as an argument (no clock
/// inside). Handlers never throw and never wait for learning: a demonstration is validated,
/// written to the store (atomic, fsync) and queued; learning runs on one worker thread, whose
/// results poll() publishes (PRIMITIVE, LEARNER_STATUS). LEARNER_STATUS also goes out once per
/// second of poll() time and after every event.
///
/// Channels: subscribes DEMONSTRATION (demonstration_t) and TEACH_COMMAND (teach_command_t,
/// raw subscriptions decoded into members, so a malformed message is counted, not printed);
/// publishes PRIMITIVE (primitive_t), LEARNER_STATUS (learner_status_t) and TEACH_REPLY
/// (teach_reply_t, receiver "learner"): one reply per FIT, RESET and SET_PARAMS, a resend gets
/// the same reply again and is not acted on twice (kitt/codec/teach_reply.hpp). FIT is refused
/// without a stored batch demonstration of the primitive, RESET of a primitive with nothing
/// stored; SET_PARAMS sets eta, states, mixtures, splice, raw all or nothing (the other names
/// are the controller's), and takes effect only once params.json is written. raw 1: refinements
/// are raw (RefinementConfig::raw), a correction with a negative correction_start gets it from
/// detectCorrectionStart(). LEARNER_STATUS's
/// last_command_sequence is the last command taken. PRIMITIVE_REQUEST (primitive_request_t, a
/// restarted controller's): the newest version of every primitive is published again.
///
/// Decisions (learner/README.md): a REFINEMENT for a primitive without a model fits version 1
/// from that demonstration alone; a REFINEMENT whose base_version is older than the newest
/// version refines the newest; FIT uses every stored BATCH demonstration of the primitive
/// received before the FIT; a second FIT makes a new version (+1).
///
/// RT-safe: no.

#include <lcm/lcm-cpp.hpp>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "kitt/core/channels.hpp"
#include "kitt/codec/teach_reply.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/learner/generation.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/learner/store.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/primitive_request_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"

namespace kitt::learner {

struct LearnerNodeConfig {
  /// Store directory (created if missing).
  std::filesystem::path store;
  /// Sample period of the published reference trajectories, s (> 0).
  double sample_period = 0.01;
  /// Generation method for fitted versions.
  GenerationMethod method = kDefaultGenerationMethod;
  /// Parameters when the store has no params.json.
  LearnerParams params;
  /// Fault-injection hook for the crash tests (see Store).
  FaultHook fault;
  /// The arm's status channel (the robot's clock; kitt/core/channels.hpp, ArmChannels).
  std::string status_channel = channels::kLwrStatus;
};

/// The primitive_t message of a version with its reference trajectory.
kitt::primitive_t toPrimitiveMessage(const PrimitiveModel& model, const Trajectory& reference,
                                     int64_t utime);

/// A demonstration_t as a Demonstration (no validation; see validateDemonstration()).
Demonstration fromMessage(const kitt::demonstration_t& msg);

class LearnerNode {
 public:
  /// Opens the store, loads the newest valid model of every primitive (a corrupted newer file
  /// is renamed *.corrupt and reported), queues their republication and the work left over in
  /// the store, and starts the worker.
  /// @throws kitt::core::ConfigError for an unusable store or config.
  LearnerNode(lcm::LCM& lcm, LearnerNodeConfig config);
  ~LearnerNode();
  LearnerNode(const LearnerNode&) = delete;
  LearnerNode& operator=(const LearnerNode&) = delete;

  /// Publishes finished results and, every second of @p wall_utime (µs, a wall clock: the
  /// periodic status must go out while the robot's clock stands still, e.g. a lockstep sim
  /// waiting for this learner), LEARNER_STATUS. Messages carry robot-clock times only: PRIMITIVE
  /// the version's own utime, LEARNER_STATUS the utime of the last LWR_STATUS seen.
  void poll(int64_t wall_utime);

  /// True when nothing is queued, running or waiting to be published.
  bool idle() const;

  /// The receiver name in TEACH_REPLY.
  static constexpr const char* kReceiver = "learner";

  /// Counters (for tests and status).
  int rejectedMessages() const { return rejected_messages_; }
  /// Resends of a command already answered (answered again, not acted on).
  int repeatedCommands() const { return repeated_commands_; }
  int publishedPrimitives() const { return published_primitives_; }

 private:
  struct PrimitiveStatus {
    int version = 0;
    int demonstrations = 0;
    int batch = 0;  ///< of which batch demonstrations
    int queued = 0;
    double last_update_duration = 0.0;
    double log_likelihood = 0.0;
    int errors = 0;
    std::string last_error;
  };
  struct Result {
    std::string primitive;
    std::string event;
    bool error = false;
    bool reset = false;
    bool counts_as_job = true;
    std::optional<PrimitiveModel> model;
    Trajectory reference;
    double duration = 0.0;
  };

  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onDemonstration(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onTeachCommand(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void onPrimitiveRequest(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void handleDemonstration(const lcm::ReceiveBuffer* rbuf);
  void handleTeachCommand(const lcm::ReceiveBuffer* rbuf);
  struct Answer {
    int8_t result = kitt::teach_reply_t::REFUSED;
    std::string reason;
    std::vector<std::string> params;
  };
  /// Acts on a FIT, RESET or SET_PARAMS; throws when the store cannot keep it.
  Answer takeCommand(const kitt::teach_command_t& command);
  void enqueue(Job job);
  void event(const std::string& primitive, const std::string& text, bool error);
  void publishStatus(const std::string& event_text);

  void workerLoop();
  Result runJob(const Job& job);
  Result learnDemonstration(const Job& job);
  Result fitBatch(const Job& job);
  Result finish(PrimitiveModel model, const Job& job, const std::string& what);

  lcm::LCM& lcm_;
  LearnerNodeConfig config_;
  Store store_;
  LearnerParams params_;

  // LCM thread state.
  kitt::demonstration_t demo_msg_;
  kitt::teach_command_t command_msg_;
  kitt::learner_status_t status_msg_;
  std::map<std::string, PrimitiveStatus> status_;
  std::set<std::string> known_ids_;
  uint64_t next_sequence_ = 1;
  int32_t last_command_sequence_ = -1;
  int64_t last_status_wall_utime_ = -1;
  /// utime of the last LWR_STATUS seen, µs (0 before the first).
  int64_t robot_utime_ = 0;
  lcm::Subscription* sub_demonstration_ = nullptr;
  lcm::Subscription* sub_command_ = nullptr;
  lcm::Subscription* sub_status_ = nullptr;
  lcm::Subscription* sub_request_ = nullptr;
  int rejected_messages_ = 0;
  int repeated_commands_ = 0;
  codec::ReplyLog replies_;
  int published_primitives_ = 0;
  std::deque<std::string> pending_events_;

  // Shared with the worker.
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Job> jobs_;
  std::deque<Result> results_;
  bool stop_ = false;
  std::atomic<bool> busy_{false};

  // Worker-only state: the newest version of every primitive.
  std::map<std::string, PrimitiveModel> models_;
  std::thread worker_;
};

}  // namespace kitt::learner
