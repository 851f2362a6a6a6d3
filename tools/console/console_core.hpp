#pragma once
/// @file
/// kitt-console's logic without I/O: what the bus delivered (BusInbox), what the browser is shown
/// (ConsoleModel: the latest state and the events, as JSON), and how often (Decimator).
///
/// Threads: BusInbox is the only shared piece; the LCM thread posts into it (a copy of the bytes
/// under a short lock, no decoding, no JSON), the streamer thread drains it. ConsoleModel and
/// Decimator belong to the streamer thread. Nothing here is real-time: the console is a monitor,
/// off the control path; what it guarantees is that it never holds up the bus (posting never
/// waits for a browser).
///
/// Time: every utime shown is the robot's clock (LWR_STATUS utime, µs). The one wall-clock value
/// is the display pacing of the Decimator (frames per second of wall time, for a person).

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace kitt::console {

/// Channels whose latest message is the state (a newer one replaces an older one not yet shown).
bool isStateChannel(const std::string& channel);
/// Channels whose every message is an event (kept in order, each shown).
bool isEventChannel(const std::string& channel);

/// One message as the bus delivered it.
struct BusMessage {
  std::string channel;
  std::vector<uint8_t> data;
};

/// Counters of the inbox since start (monotonic).
struct InboxCounters {
  int64_t state_messages = 0;   ///< state-channel messages posted
  int64_t state_replaced = 0;   ///< state messages replaced by a newer one before being drained
  int64_t events = 0;           ///< event-channel messages posted
  int64_t events_dropped = 0;   ///< events dropped because the queue was full (oldest first)
  int64_t ignored = 0;          ///< messages of channels the console does not show
};

/// What the LCM thread hands to the streamer thread: per state channel the latest message, and
/// the events in arrival order in a queue of bounded length (when it is full, the oldest event is
/// dropped and counted). Thread-safe. post() copies the bytes into buffers that keep their
/// capacity, so after warm-up it does not allocate for state channels.
class BusInbox {
 public:
  /// @param event_capacity events held at most (>= 1). @throws std::invalid_argument if < 1.
  explicit BusInbox(size_t event_capacity = 1024);

  /// Called by the LCM thread for every message. Never blocks on anything but the inbox's own
  /// short lock.
  void post(const std::string& channel, const void* data, size_t size);

  /// Moves the fresh state messages (one per channel, only those posted since the last drain)
  /// and every queued event into @p states and @p events (both cleared first).
  void drain(std::vector<BusMessage>& states, std::vector<BusMessage>& events);
  /// Only the fresh state messages (the streamer takes them once per frame: a state replaced
  /// before then is never decoded).
  void drainStates(std::vector<BusMessage>& states);
  /// Only the queued events.
  void drainEvents(std::vector<BusMessage>& events);

  InboxCounters counters() const;

 private:
  struct Slot {
    std::vector<uint8_t> data;
    bool fresh = false;
  };
  const size_t event_capacity_;
  mutable std::mutex mutex_;
  std::map<std::string, Slot> latest_;
  std::deque<BusMessage> events_;
  InboxCounters counters_;
};

/// Decides when the streamer sends a state frame: one per period of wall time on a fixed
/// schedule (at the rate on average, whatever the tick), and only when there is a state not yet
/// sent.
class Decimator {
 public:
  /// @param rate_hz frames per second (> 0). @throws std::invalid_argument otherwise.
  explicit Decimator(double rate_hz);
  /// True when a frame of state @p version (bumped on every new state) is due at wall time
  /// @p now_s; then records it as sent.
  bool due(double now_s, int64_t version);
  double period() const { return period_; }

 private:
  double period_;
  double next_due_s_ = -1e300;
  int64_t last_version_ = -1;
};

/// What happened to one message given to ConsoleModel::ingest.
enum class IngestResult : uint8_t {
  kState,     ///< the state changed
  kEvent,     ///< an event (its JSON is appended to the caller's list)
  kRejected,  ///< undecodable, wrong size, non-finite or otherwise invalid: counted, state kept
  kIgnored,   ///< a channel the console does not show
};

/// Limits of what the model keeps and sends.
struct ModelLimits {
  size_t max_path_points = 400;      ///< points per path sent (longer paths are subsampled)
  size_t versions_per_primitive = 4; ///< newest versions kept per primitive (older: faded)
  size_t demonstrations = 12;        ///< newest demonstrations kept
  size_t events = 100;               ///< newest events kept for a browser that connects late
};

/// The console's view of the system: the latest state of each stream, decoded and validated,
/// the recent events; encoded as JSON messages for the browser and for GET /api/state.
/// Messages (field "type"): "hello" (robot, everything a new browser needs), "state" (the
/// decimated state), "world" (SIM_WORLD), "event" (one per event message).
class ConsoleModel {
 public:
  /// @param joint_names the robot's joints, base to tip (from its URDF); its size is the joint
  /// count that LWR_STATUS and LWR_COMMAND must have. @param urdf_url where the page loads the
  /// URDF from.
  ConsoleModel(std::vector<std::string> joint_names, std::string urdf_url,
               ModelLimits limits = {});

  /// Decodes and validates one message of @p channel; on kEvent appends the event's JSON to
  /// @p events. Never throws on bad bytes: they are counted (rejected_by_channel) and change
  /// nothing.
  IngestResult ingest(const std::string& channel, const uint8_t* data, size_t size,
                      std::vector<nlohmann::json>& events);

  /// GET /api/state and the "state" frame: utime (µs of the latest LWR_STATUS, -1 before the
  /// first), joint_position (rad, empty before the first), the commanded pose, the controller's
  /// mode and stack weights, force, contact, errors, the driver's quality and counters.
  nlohmann::json state() const;
  /// The last SIM_WORLD as a "world" message (null before the first).
  nlohmann::json world() const;
  /// For a browser that just connected: robot, state, world, primitives, demonstrations, the
  /// recent events.
  nlohmann::json hello() const;

  /// µs of the latest valid LWR_STATUS (-1 before the first).
  int64_t utime() const { return utime_; }
  /// Bumped on every change of the state (for the Decimator).
  int64_t stateVersion() const { return state_version_; }
  /// Bumped on every SIM_WORLD taken.
  int64_t worldVersion() const { return world_version_; }
  /// Rejected messages per channel since start (state "counters": "decoded" counts the
  /// messages taken per channel, "rejected" those refused).
  const std::map<std::string, int64_t>& rejectedByChannel() const { return rejected_; }
  /// Counters the node adds to the state (inbox, WebSocket), shown under "counters".
  void setExtraCounters(nlohmann::json counters) { extra_counters_ = std::move(counters); }

 private:
  IngestResult reject(const std::string& channel);
  void remember(const nlohmann::json& event);

  std::vector<std::string> joint_names_;
  std::string urdf_url_;
  ModelLimits limits_;
  int64_t state_version_ = 0;
  int64_t world_version_ = 0;
  nlohmann::json status_ = nlohmann::json::object();   // from LWR_STATUS
  nlohmann::json command_ = nlohmann::json::object();  // from LWR_COMMAND
  nlohmann::json ttc_ = nlohmann::json::object();      // from TTC_STATUS
  nlohmann::json driver_ = nlohmann::json::object();   // from LWR_FRI_STATE
  nlohmann::json learner_ = nlohmann::json::object();  // from LEARNER_STATUS
  nlohmann::json world_;    // from SIM_WORLD
  int64_t utime_ = -1;
  std::map<std::string, std::deque<nlohmann::json>> primitives_;  // name -> newest versions
  std::deque<nlohmann::json> demonstrations_;
  std::deque<nlohmann::json> recent_events_;
  std::map<std::string, int64_t> decoded_;   // messages taken from the inbox, per channel
  std::map<std::string, int64_t> rejected_;
  nlohmann::json extra_counters_ = nlohmann::json::object();
};

/// Subsamples a row-major path of @p num_samples points of @p dim coordinates to at most
/// @p max_points points (first and last kept), as [[x, y, z], ...] (dims beyond 3 dropped,
/// missing ones 0). Returns an empty array when the sizes do not match.
nlohmann::json pathJson(const std::vector<std::vector<double>>& position, size_t max_points);

/// Names of the controller's modes (ttc_status_t MODE_*) and the FRI link quality
/// (lwr_fri_state_t QUALITY_*); "UNKNOWN(n)" for other values.
std::string modeName(int mode);
std::string qualityName(int quality);

}  // namespace kitt::console
