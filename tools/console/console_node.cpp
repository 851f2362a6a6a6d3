#include "kitt/bus/bus.hpp"
#include "console_node.hpp"

#include <civetweb.h>
#include <pthread.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/teach_reply_t.hpp"
#include "teach_node.hpp"

namespace kitt::console {

namespace fs = std::filesystem;
using core::ConfigError;
using nlohmann::json;

namespace {

ConsoleNode* self(const mg_connection* conn) {
  return static_cast<ConsoleNode*>(mg_get_user_data(mg_get_context(conn)));
}

int apiState(mg_connection* conn, void* /*cbdata*/) { return self(conn)->onApiState(conn); }
int robotFile(mg_connection* conn, void* /*cbdata*/) { return self(conn)->onRobotFile(conn); }
int wsConnect(const mg_connection* conn, void* /*cbdata*/) { return self(conn)->onWsConnect(conn); }
void wsReady(mg_connection* conn, void* /*cbdata*/) { self(conn)->onWsReady(conn); }
int wsData(mg_connection* conn, int bits, char* data, size_t len, void* /*cbdata*/) {
  return self(conn)->onWsData(conn, bits, data, len);
}
void wsClose(const mg_connection* conn, void* /*cbdata*/) { self(conn)->onWsClose(conn); }

// The LCM thread's rest between batches (a frame is 16.7 ms at 60 Hz).
constexpr int kBatchPeriodMs = 8;

double wallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

ConsoleNode::ConsoleNode(const ConsoleConfig& config)
    : config_(config),
      inbox_(config.event_capacity),
      model_(config.joint_names, "/robot/" + fs::path(config.urdf_path).filename().string()),
      desk_(teach::newSequence(), config.desk) {
  if (config_.port < 1 || config_.port > 65535) {
    throw ConfigError("kitt-console: --port " + std::to_string(config_.port) +
                      " is not a TCP port (1..65535)");
  }
  channels::validate(config_.channels, "kitt-console");
  if (!(config_.rate_hz >= 1.0 && config_.rate_hz <= 1000.0)) {
    throw ConfigError("kitt-console: --rate " + std::to_string(config_.rate_hz) +
                      " Hz is outside 1..1000 Hz");
  }
  if (!fs::is_regular_file(fs::path(config_.web_dir) / "index.html")) {
    throw ConfigError("kitt-console: the page bundle is missing: no index.html in '" +
                      config_.web_dir + "' (build the target kitt_console_web)");
  }
  if (!fs::is_regular_file(config_.urdf_path)) {
    throw ConfigError("kitt-console: the URDF '" + config_.urdf_path + "' does not exist");
  }
  const fs::path urdf = fs::absolute(config_.urdf_path);
  urdf_dir_ = urdf.parent_path().string();
  urdf_name_ = urdf.filename().string();
  state_json_ = model_.state().dump();

  lcm_ = bus::open(config_.lcm_url, "kitt-console");
  UdpmUrl udpm;
  if (parseUdpmUrl(config_.lcm_url, udpm)) {
    // udpm://: the group read in batches (udpm_reader.hpp); LCM only publishes, and with no
    // subscription it never starts its receive thread.
    udpm_ = std::make_unique<UdpmReceiver>(udpm);
    if (udpm_->receiveBufferBytes() < (1 << 20)) {
      std::fprintf(stderr,
                   "kitt-console: the bus socket's receive buffer is %d bytes (net.core.rmem_max): "
                   "large messages (demonstrations) may be lost while the console rests; "
                   "counted as bus_kernel_dropped in /api/state\n",
                   udpm_->receiveBufferBytes());
    }
  } else {
    lcm::Subscription* sub = lcm_->subscribe(".*", &ConsoleNode::onLcm, this);
    // The LCM thread only copies into the inbox; a deep queue covers its scheduling stalls.
    sub->setQueueCapacity(100000);
  }

  mg_init_library(MG_FEATURES_WEBSOCKET);
  const std::string ports = config_.bind + ":" + std::to_string(config_.port);
  const char* options[] = {"document_root", config_.web_dir.c_str(),
                           "listening_ports", ports.c_str(),
                           "num_threads", "8",
                           "enable_directory_listing", "no",
                           "request_timeout_ms", "10000",
                           nullptr};
  mg_callbacks callbacks{};
  mg_init_data init{};
  init.callbacks = &callbacks;
  init.user_data = this;
  init.configuration_options = options;
  char text[256] = {0};
  unsigned code = 0;
  mg_error_data error{};
  error.code = &code;
  error.text = text;
  error.text_buffer_size = sizeof(text);
  ctx_ = mg_start2(&init, &error);
  if (ctx_ == nullptr) {
    throw ConfigError("kitt-console: cannot listen on " + ports + ": " +
                      (text[0] != '\0' ? std::string(text) : "unknown error") +
                      " (port in use? pass --port)");
  }
  mg_set_request_handler(ctx_, "/api/state$", apiState, nullptr);
  mg_set_request_handler(ctx_, "/robot/", robotFile, nullptr);
  mg_set_websocket_handler(ctx_, "/ws$", wsConnect, wsReady, wsData, wsClose, nullptr);
  lcm_thread_ = std::thread([this] { lcmLoop(); });
}

ConsoleNode::~ConsoleNode() {
  lcm_stop_.store(true);
  if (lcm_thread_.joinable()) lcm_thread_.join();
  if (ctx_ != nullptr) mg_stop(ctx_);
}

std::string ConsoleNode::url() const {
  const std::string host = config_.bind == "0.0.0.0" ? "127.0.0.1" : config_.bind;
  return "http://" + host + ":" + std::to_string(config_.port) + "/";
}

void ConsoleNode::lcmLoop() {
  // In batches: after a message, everything queued is dispatched, then the thread rests for
  // kBatchPeriod while LCM queues what arrives (a few wake-ups per frame instead of one per
  // message of a 1 kHz bus; the subscription's queue holds far more than a period's worth).
  const auto batch_period = std::chrono::milliseconds(kBatchPeriodMs);
  pthread_setname_np(pthread_self(), "console-bus");  // for top -H and bench_console
  if (udpm_ != nullptr) {
    const UdpmAssembler::Sink sink = [this](const std::string& channel, const uint8_t* data,
                                            size_t size) { postCanonical(channel, data, size); };
    while (!lcm_stop_.load()) {
      if (!udpm_->wait(50)) continue;
      udpm_->drain(assembler_, sink);
      {
        const std::lock_guard<std::mutex> lock(udpm_mutex_);
        udpm_counters_ = assembler_.counters();
      }
      // A fragmented message in progress is read on at once: its other fragments are already
      // on their way and would fill the socket's buffer during a rest.
      if (!assembler_.pending()) std::this_thread::sleep_for(batch_period);
    }
    return;
  }
  while (!lcm_stop_.load()) {
    if (lcm_->handleTimeout(50) <= 0) continue;
    while (!lcm_stop_.load() && lcm_->handleTimeout(0) > 0) {
    }
    std::this_thread::sleep_for(batch_period);
  }
}

void ConsoleNode::onLcm(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
  postCanonical(channel, rbuf->data, rbuf->data_size);
}

void ConsoleNode::postCanonical(const std::string& channel, const void* data, size_t size) {
  // The arm's channels under kitt's names (the page and ConsoleModel know only those).
  static const std::string kStatus = channels::kLwrStatus;
  static const std::string kCommand = channels::kLwrCommand;
  static const std::string kFriState = channels::kLwrFriState;
  static const std::string kIgnored = "";
  const channels::ArmChannels& arm = config_.channels;
  const std::string* name = &channel;
  if (channel == arm.status) {
    name = &kStatus;
  } else if (channel == arm.command) {
    name = &kCommand;
  } else if (channel == arm.fri_state) {
    name = &kFriState;
  } else if (channel == kStatus || channel == kCommand || channel == kFriState) {
    name = &kIgnored;  // a kitt name given to another channel: not this arm's
  }
  inbox_.post(*name, data, size);
}

void ConsoleNode::run(const std::atomic<bool>& stop) {
  Decimator decimator(config_.rate_hz);
  int64_t world_sent = 0;
  // One tick per frame: an event waits at most a frame.
  const auto tick_period = std::chrono::duration<double>(decimator.period());
  auto next = std::chrono::steady_clock::now();
  while (!stop.load()) {
    tick(wallSeconds(), decimator, world_sent);
    next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(tick_period);
    const auto now = std::chrono::steady_clock::now();
    if (next < now) next = now;  // behind (a slow browser): skip the frames, never queue them
    std::this_thread::sleep_until(next);
  }
}

void ConsoleNode::tick(double now_s, Decimator& decimator, int64_t& world_sent) {
  // Events every tick; the state once per frame period (what was replaced in between is
  // never decoded).
  std::vector<BusMessage> events;
  inbox_.drainEvents(events);
  std::vector<json> event_json;
  for (const BusMessage& m : events) model_.ingest(m.channel, m.data.data(), m.data.size(), event_json);
  handleCommands(now_s, events);
  // The frame schedule (a new "version" every tick: due once per period).
  const bool refresh = decimator.due(now_s, ++ticks_);
  if (refresh) {
    std::vector<BusMessage> states;
    inbox_.drainStates(states);
    for (const BusMessage& m : states) model_.ingest(m.channel, m.data.data(), m.data.size(), event_json);
    robot_utime_.store(model_.utime());
  }

  {
    // Browsers that connected since the last tick get everything they need first.
    const std::lock_guard<std::mutex> lock(clients_mutex_);
    bool any_new = false;
    for (const Client& c : clients_) any_new = any_new || !c.greeted;
    if (any_new) {
      model_.setExtraCounters(counters());
      const std::string hello = model_.hello().dump();
      for (Client& c : clients_) {
        if (c.greeted || c.failed) continue;
        c.greeted = true;
        if (mg_websocket_write(c.conn, MG_WEBSOCKET_OPCODE_TEXT, hello.data(), hello.size()) <= 0) {
          c.failed = true;
        }
      }
    }
  }
  for (const json& e : event_json) broadcast(e.dump());
  if (model_.worldVersion() != world_sent) {
    world_sent = model_.worldVersion();
    broadcast(model_.world().dump());
  }
  // A frame for the browsers when the state changed; GET /api/state's JSON at the frame rate
  // in any case (its counters move without a new state).
  if (!refresh) return;
  const bool frame = model_.stateVersion() != frame_version_;
  frame_version_ = model_.stateVersion();
  {
    model_.setExtraCounters(counters());
    std::string text = model_.state().dump();
    if (frame) broadcast(text);
    const std::lock_guard<std::mutex> lock(state_mutex_);
    state_json_ = std::move(text);
  }
}

void ConsoleNode::broadcast(const std::string& text) {
  const std::lock_guard<std::mutex> lock(clients_mutex_);
  for (Client& c : clients_) {
    if (!c.greeted || c.failed) continue;
    if (mg_websocket_write(c.conn, MG_WEBSOCKET_OPCODE_TEXT, text.data(), text.size()) > 0) {
      frames_sent_.fetch_add(1);
    } else {
      // A browser that cannot take frames gets none until it reconnects.
      c.failed = true;
      frames_failed_.fetch_add(1);
    }
  }
}

json ConsoleNode::counters() const {
  const InboxCounters ic = inbox_.counters();
  UdpmCounters uc;
  {
    const std::lock_guard<std::mutex> lock(udpm_mutex_);
    uc = udpm_counters_;
  }
  return {{"bus_reader", udpm_ != nullptr ? "udpm batches" : "lcm"},
          {"bus_datagrams", uc.datagrams},
          {"bus_malformed", uc.malformed},
          {"bus_incomplete", uc.incomplete},
          {"bus_kernel_dropped", uc.kernel_dropped},
          {"bus_state_messages", ic.state_messages},
          {"bus_state_replaced", ic.state_replaced},
          {"bus_events", ic.events},
          {"bus_events_dropped", ic.events_dropped},
          {"bus_ignored", ic.ignored},
          {"ws_clients", clients_now_.load()},
          {"ws_clients_total", clients_total_.load()},
          {"ws_messages", ws_messages_.load()},
          {"ws_rejected", ws_rejected_.load()},
          {"ws_frames_sent", frames_sent_.load()},
          {"ws_frames_failed", frames_failed_.load()},
          {"commands_sent", commands_sent_.load()},
          {"commands_invalid", commands_invalid_.load()}};
}

int ConsoleNode::onApiState(mg_connection* conn) {
  std::string body;
  {
    const std::lock_guard<std::mutex> lock(state_mutex_);
    body = state_json_;
  }
  mg_send_http_ok(conn, "application/json", static_cast<long long>(body.size()));
  mg_write(conn, body.data(), body.size());
  return 200;
}

int ConsoleNode::onRobotFile(mg_connection* conn) {
  const mg_request_info* ri = mg_get_request_info(conn);
  const std::string uri = ri->local_uri != nullptr ? ri->local_uri : "";
  const std::string rel = uri.substr(std::strlen("/robot/"));
  // Only files below the URDF's folder: no "..", no absolute paths.
  if (rel.empty() || rel.find("..") != std::string::npos || rel[0] == '/') {
    mg_send_http_error(conn, 404, "%s", "not found");
    return 404;
  }
  const fs::path file = fs::path(urdf_dir_) / rel;
  if (!fs::is_regular_file(file)) {
    mg_send_http_error(conn, 404, "%s", "not found");
    return 404;
  }
  const bool is_urdf = rel == urdf_name_;
  mg_send_mime_file(conn, file.c_str(), is_urdf ? "application/xml" : nullptr);
  return 200;
}

int ConsoleNode::onWsConnect(const mg_connection* /*conn*/) { return 0; }

void ConsoleNode::onWsReady(mg_connection* conn) {
  const std::lock_guard<std::mutex> lock(clients_mutex_);
  clients_.push_back(Client{conn, false, false});
  clients_total_.fetch_add(1);
  clients_now_.store(static_cast<int64_t>(clients_.size()));
}

int ConsoleNode::onWsData(mg_connection* /*conn*/, int bits, char* data, size_t len) {
  const int opcode = bits & 0x0f;
  if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return 0;
  if (opcode == MG_WEBSOCKET_OPCODE_PING || opcode == MG_WEBSOCKET_OPCODE_PONG) return 1;
  ws_messages_.fetch_add(1);
  // The one thing a browser may send: {"id": ..., "command": "WORDS"} (kitt-teach's words).
  json msg = json::parse(data, data + len, nullptr, false);
  if (opcode == MG_WEBSOCKET_OPCODE_TEXT && msg.is_object() && msg.contains("command") &&
      msg["command"].is_string()) {
    const std::lock_guard<std::mutex> lock(requests_mutex_);
    requests_.push_back(std::move(msg));
  } else {
    ws_rejected_.fetch_add(1);
  }
  return 1;
}

void ConsoleNode::onWsClose(const mg_connection* conn) {
  const std::lock_guard<std::mutex> lock(clients_mutex_);
  for (auto it = clients_.begin(); it != clients_.end(); ++it) {
    if (it->conn == conn) {
      clients_.erase(it);
      break;
    }
  }
  clients_now_.store(static_cast<int64_t>(clients_.size()));
}

void ConsoleNode::handleCommands(double now_s, const std::vector<BusMessage>& events) {
  std::vector<json> requests;
  {
    const std::lock_guard<std::mutex> lock(requests_mutex_);
    requests.swap(requests_);
  }
  for (const json& r : requests) broadcast(desk_.submit(r, now_s).dump());
  for (const BusMessage& m : events) {
    if (m.channel != channels::kTeachReply) continue;
    kitt::teach_reply_t reply;
    if (reply.decode(m.data.data(), 0, static_cast<int>(m.data.size())) >= 0) desk_.onReply(reply);
  }
  std::vector<kitt::teach_command_t> to_send;
  const std::vector<json> finished = desk_.poll(now_s, robot_utime_.load(), to_send);
  for (const kitt::teach_command_t& c : to_send) lcm_->publish(channels::kTeachCommand, &c);
  commands_sent_.store(desk_.published());
  commands_invalid_.store(desk_.invalid());
  for (const json& f : finished) broadcast(f.dump());
}

}  // namespace kitt::console
