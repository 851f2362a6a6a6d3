#pragma once
/// @file
/// kitt-console's edge: the LCM bus in, an HTTP + WebSocket server (CivetWeb) out.
///
/// Threads:
/// - the bus thread ("console-bus") reads the bus in batches: on udpm:// the multicast group
///   itself (udpm_reader.hpp: everything the socket holds, then a rest of 8 ms, so a 1 kHz bus
///   wakes it about 120 times a second, not 3000; LCM then only publishes), on other providers
///   LCM's subscription (everything queued, then the same rest). It only copies each message
///   into the BusInbox (the latest state per channel, the events in a bounded queue): it never
///   waits for a browser, so a slow or stalled browser costs frames, never bus messages;
/// - the streamer thread (run()) takes the events from the inbox twice per frame and the state
///   once per frame, decodes and validates (ConsoleModel), sends every event and the state frames
///   to each WebSocket client, and keeps the JSON of GET /api/state;
/// - CivetWeb's worker threads serve the page, the URDF and /api/state, and take what browsers
///   send: a command ({"id", "command": kitt-teach's words}) goes to the streamer, which checks
///   it, publishes it on TEACH_COMMAND, resends it until the receivers answer on TEACH_REPLY or
///   the timeout, and sends each outcome to every browser (OperatorDesk); anything else is
///   counted and ignored.
/// Not real-time: a monitor, off the control path.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "console_core.hpp"
#include "operator_desk.hpp"
#include "udpm_reader.hpp"
#include "kitt/core/channels.hpp"

struct mg_context;
struct mg_connection;

namespace kitt::console {

struct ConsoleConfig {
  std::string lcm_url;             ///< the bus ("" = LCM's default / $LCM_DEFAULT_URL)
  std::string bind = "127.0.0.1";  ///< IPv4 address the server listens on
  int port = 8765;                 ///< TCP port, 1..65535
  std::string urdf_path;           ///< the robot's URDF, served to the page
  std::vector<std::string> joint_names;  ///< the chain's joints, base to tip (LWR_STATUS order)
  std::string web_dir;             ///< the bundled page (index.html, console.js, ...)
  double rate_hz = 60.0;           ///< state frames per second of wall time, 1..1000
  size_t event_capacity = 1024;    ///< events queued at most between two frames
  DeskConfig desk;                 ///< operator commands: reply timeout, resend period
  /// The arm's channels; the page sees them under kitt's names (LWR_STATUS, ...), and kitt's
  /// default names that were renamed are ignored.
  channels::ArmChannels channels;
};

class ConsoleNode {
 public:
  /// Opens the bus and starts the server. @throws core::ConfigError with one clear line: bad
  /// port or rate, a missing page bundle or URDF, a bus that does not open, a port in use.
  explicit ConsoleNode(const ConsoleConfig& config);
  ConsoleNode(const ConsoleNode&) = delete;
  ConsoleNode& operator=(const ConsoleNode&) = delete;
  /// Stops the server and the LCM thread.
  ~ConsoleNode();

  /// The page's address ("http://127.0.0.1:8765/").
  std::string url() const;

  /// Streams until @p stop becomes true.
  void run(const std::atomic<bool>& stop);

  // CivetWeb's callbacks (public for the C trampolines; not an API).
  int onApiState(mg_connection* conn);
  int onRobotFile(mg_connection* conn);
  int onWsConnect(const mg_connection* conn);
  void onWsReady(mg_connection* conn);
  int onWsData(mg_connection* conn, int bits, char* data, size_t len);
  void onWsClose(const mg_connection* conn);

 private:
  struct Client {
    mg_connection* conn = nullptr;
    bool greeted = false;
    bool failed = false;
  };
  void lcmLoop();
  void postCanonical(const std::string& channel, const void* data, size_t size);
  void onLcm(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void tick(double now_s, Decimator& decimator, int64_t& world_sent);
  void broadcast(const std::string& text);
  void handleCommands(double now_s, const std::vector<BusMessage>& events);
  nlohmann::json counters() const;

  ConsoleConfig config_;
  int64_t ticks_ = 0;          // streamer ticks so far
  int64_t frame_version_ = -1;  // model state version of the last frame sent
  std::string urdf_dir_;
  std::string urdf_name_;
  BusInbox inbox_;
  ConsoleModel model_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<UdpmReceiver> udpm_;  // udpm:// only: the bus read in batches
  UdpmAssembler assembler_;             // the bus thread's
  mutable std::mutex udpm_mutex_;
  UdpmCounters udpm_counters_;          // a copy for counters(), guarded by udpm_mutex_
  std::atomic<bool> lcm_stop_{false};
  std::thread lcm_thread_;
  mg_context* ctx_ = nullptr;

  mutable std::mutex clients_mutex_;
  std::vector<Client> clients_;

  mutable std::mutex state_mutex_;
  std::string state_json_;

  OperatorDesk desk_;  // the streamer thread's
  std::mutex requests_mutex_;
  std::vector<nlohmann::json> requests_;  // browsers' commands not yet taken by the streamer

  std::atomic<int64_t> ws_messages_{0};
  std::atomic<int64_t> ws_rejected_{0};
  std::atomic<int64_t> commands_sent_{0};     // TEACH_COMMAND messages published (with resends)
  std::atomic<int64_t> commands_invalid_{0};  // commands not sent (bad words, out of limits)
  std::atomic<int64_t> frames_sent_{0};
  std::atomic<int64_t> frames_failed_{0};
  std::atomic<int64_t> clients_total_{0};
  std::atomic<int64_t> clients_now_{0};
  std::atomic<int64_t> robot_utime_{-1};  // µs of the latest LWR_STATUS shown
};

}  // namespace kitt::console
