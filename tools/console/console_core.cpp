#include "console_core.hpp"

#include "operator_desk.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/robot_state.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/learner_status_t.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_fri_state_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/primitive_t.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/sim_world_t.hpp"
#include "kitt/teach_command_t.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::console {

using nlohmann::json;

bool isStateChannel(const std::string& channel) {
  return channel == channels::kLwrStatus || channel == channels::kLwrCommand ||
         channel == channels::kTtcStatus || channel == channels::kLwrFriState ||
         channel == channels::kSimWorld;
}

bool isEventChannel(const std::string& channel) {
  return channel == channels::kTeachCommand || channel == channels::kSimPush ||
         channel == channels::kDemonstration || channel == channels::kPrimitive ||
         channel == channels::kLearnerStatus || channel == channels::kTeachReply;
}

// --- BusInbox ---------------------------------------------------------------------------------

BusInbox::BusInbox(size_t event_capacity) : event_capacity_(event_capacity) {
  if (event_capacity_ < 1) throw std::invalid_argument("BusInbox: event capacity 0, must be >= 1");
}

void BusInbox::post(const std::string& channel, const void* data, size_t size) {
  const auto* bytes = static_cast<const uint8_t*>(data);
  const std::lock_guard<std::mutex> lock(mutex_);
  if (isStateChannel(channel)) {
    Slot& slot = latest_[channel];
    if (slot.fresh) ++counters_.state_replaced;
    slot.data.assign(bytes, bytes + size);
    slot.fresh = true;
    ++counters_.state_messages;
  } else if (isEventChannel(channel)) {
    if (events_.size() >= event_capacity_) {
      events_.pop_front();
      ++counters_.events_dropped;
    }
    events_.push_back(BusMessage{channel, std::vector<uint8_t>(bytes, bytes + size)});
    ++counters_.events;
  } else {
    ++counters_.ignored;
  }
}

void BusInbox::drain(std::vector<BusMessage>& states, std::vector<BusMessage>& events) {
  drainStates(states);
  drainEvents(events);
}

void BusInbox::drainStates(std::vector<BusMessage>& states) {
  states.clear();
  const std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [channel, slot] : latest_) {
    if (!slot.fresh) continue;
    states.push_back(BusMessage{channel, slot.data});
    slot.fresh = false;
  }
}

void BusInbox::drainEvents(std::vector<BusMessage>& events) {
  events.clear();
  const std::lock_guard<std::mutex> lock(mutex_);
  events.assign(std::make_move_iterator(events_.begin()), std::make_move_iterator(events_.end()));
  events_.clear();
}

InboxCounters BusInbox::counters() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

// --- Decimator --------------------------------------------------------------------------------

Decimator::Decimator(double rate_hz) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) {
    throw std::invalid_argument("Decimator: rate " + std::to_string(rate_hz) +
                                " Hz, must be > 0 and finite");
  }
  period_ = 1.0 / rate_hz;
}

bool Decimator::due(double now_s, int64_t version) {
  if (version == last_version_ || now_s < next_due_s_) return false;
  // On schedule (within a period of it): the next frame one period after this one was due, so
  // that ticks that are not a multiple of the period keep the rate. Behind (nothing new for a
  // while): one period from now.
  next_due_s_ = now_s - next_due_s_ < period_ ? next_due_s_ + period_ : now_s + period_;
  last_version_ = version;
  return true;
}

// --- helpers ----------------------------------------------------------------------------------

namespace {

bool finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

template <size_t N>
bool finite(const double (&v)[N]) {
  return std::all_of(std::begin(v), std::end(v), [](double x) { return std::isfinite(x); });
}

template <size_t N>
json array(const double (&v)[N]) {
  return json(std::vector<double>(std::begin(v), std::end(v)));
}

// An lcm-gen type from bytes: false when the fingerprint or the layout does not match.
template <typename Msg>
bool decodeBytes(const uint8_t* data, size_t size, Msg& msg) {
  if (size > static_cast<size_t>(INT32_MAX)) return false;
  return msg.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
}

const char* commandName(int command) {
  switch (command) {
    case kitt::teach_command_t::TEACH: return "TEACH";
    case kitt::teach_command_t::RECORD_START: return "RECORD_START";
    case kitt::teach_command_t::RECORD_STOP: return "RECORD_STOP";
    case kitt::teach_command_t::EXECUTE: return "EXECUTE";
    case kitt::teach_command_t::STOP: return "STOP";
    case kitt::teach_command_t::HOME: return "HOME";
    case kitt::teach_command_t::SET_PARAMS: return "SET_PARAMS";
    case kitt::teach_command_t::CLEAR_TARGETS: return "CLEAR_TARGETS";
    case kitt::teach_command_t::FIT: return "FIT";
    case kitt::teach_command_t::RESET: return "RESET";
    default: return "UNKNOWN";
  }
}

bool finiteRows(const std::vector<std::vector<double>>& rows) {
  return std::all_of(rows.begin(), rows.end(), [](const auto& r) { return finite(r); });
}

template <typename T>
void keepNewest(std::deque<T>& q, T value, size_t n) {
  q.push_back(std::move(value));
  while (q.size() > n) q.pop_front();
}

}  // namespace

std::string modeName(int mode) {
  static const char* const kNames[] = {"IDLE",    "TEACH", "WAIT_GRASP", "WAIT_RELEASE",
                                       "EXECUTE", "HOME",  "IMPEDANCE",  "FAULT"};
  if (mode >= 0 && mode < 8) return kNames[mode];
  return "UNKNOWN(" + std::to_string(mode) + ")";
}

std::string qualityName(int quality) {
  static const char* const kNames[] = {"UNACCEPTABLE", "BAD", "OK", "PERFECT"};
  if (quality >= 0 && quality < 4) return kNames[quality];
  return "UNKNOWN(" + std::to_string(quality) + ")";
}

json pathJson(const std::vector<std::vector<double>>& position, size_t max_points) {
  json out = json::array();
  const size_t n = position.size();
  if (n == 0 || max_points == 0) return out;
  const size_t m = std::min(n, std::max<size_t>(max_points, 2));
  for (size_t k = 0; k < m; ++k) {
    // Evenly spaced indices, first and last included.
    const size_t i = m == 1 ? 0 : (k * (n - 1)) / (m - 1);
    const std::vector<double>& p = position[i];
    out.push_back({p.size() > 0 ? p[0] : 0.0, p.size() > 1 ? p[1] : 0.0,
                   p.size() > 2 ? p[2] : 0.0});
  }
  return out;
}

// --- ConsoleModel -----------------------------------------------------------------------------

ConsoleModel::ConsoleModel(std::vector<std::string> joint_names, std::string urdf_url,
                           ModelLimits limits)
    : joint_names_(std::move(joint_names)), urdf_url_(std::move(urdf_url)), limits_(limits) {}

IngestResult ConsoleModel::reject(const std::string& channel) {
  ++rejected_[channel];
  return IngestResult::kRejected;
}

void ConsoleModel::remember(const json& event) {
  keepNewest(recent_events_, event, limits_.events);
}

IngestResult ConsoleModel::ingest(const std::string& channel, const uint8_t* data, size_t size,
                                  std::vector<json>& events) {
  if (!isStateChannel(channel) && !isEventChannel(channel)) return IngestResult::kIgnored;
  ++decoded_[channel];
  const int n = static_cast<int>(joint_names_.size());

  if (channel == channels::kLwrStatus) {
    kitt::lwr_status_t msg;
    core::RobotStatus st;
    if (!codec::decodeStatusBytes(data, size, msg) ||
        codec::decodeStatus(msg, n, st) != codec::DecodeStatus::kOk) {
      return reject(channel);
    }
    utime_ = msg.utime;
    status_ = {{"joint_position", msg.joint_position_measured},
               {"joint_velocity", msg.joint_velocity_estimated},
               {"joint_torque_external", msg.joint_torque_external}};
    ++state_version_;
    return IngestResult::kState;
  }
  if (channel == channels::kLwrCommand) {
    kitt::lwr_command_t msg;
    core::JointCommand cmd;
    cmd.resize(n);
    if (!codec::decodeCommandBytes(data, size, msg) ||
        codec::decodeCommand(msg, n, cmd) != codec::DecodeStatus::kOk) {
      return reject(channel);
    }
    command_ = {{"utime", msg.utime},
                {"joint_position", msg.joint_position},
                {"joint_torque", msg.joint_torque}};
    ++state_version_;
    return IngestResult::kState;
  }
  if (channel == channels::kTtcStatus) {
    kitt::ttc_status_t m;
    if (!decodeBytes(data, size, m) || !finite(m.weights) || !finite(m.force_external) ||
        !std::isfinite(m.force_norm) || !finite(m.contact_point) ||
        !finite(m.ee_position_desired) || !finite(m.ee_position_measured) ||
        !std::isfinite(m.ee_position_error) || !std::isfinite(m.ns_error) ||
        !finite(m.ns_point_desired) || !finite(m.ns_point_measured) ||
        !std::isfinite(m.execution_time)) {
      return reject(channel);
    }
    ttc_ = {{"utime", m.utime},
            {"mode", modeName(m.mode)},
            {"mode_id", m.mode},
            {"last_command_sequence", m.last_command_sequence},
            {"stack_names", m.stack_names},
            {"weights", m.weights},
            {"desired_stack", m.desired_stack},
            {"force_external", array(m.force_external)},
            {"force_norm", m.force_norm},
            {"contact_link", m.contact_link},
            {"contact_point", array(m.contact_point)},
            {"ee_position_desired", array(m.ee_position_desired)},
            {"ee_position_measured", array(m.ee_position_measured)},
            {"ee_position_error", m.ee_position_error},
            {"ns_link", m.ns_link},
            {"ns_point_desired", array(m.ns_point_desired)},
            {"ns_point_measured", array(m.ns_point_measured)},
            {"ns_error", m.ns_error},
            {"primitive", m.primitive},
            {"primitive_version", m.primitive_version},
            {"execution_time", m.execution_time},
            {"step_time_ns", m.step_time_ns},
            {"overruns", m.overruns},
            {"rejected_inputs", m.rejected_inputs},
            {"limited_steps", m.limited_steps}};
    ++state_version_;
    return IngestResult::kState;
  }
  if (channel == channels::kLwrFriState) {
    kitt::lwr_fri_state_t m;
    if (!decodeBytes(data, size, m)) return reject(channel);
    driver_ = {{"utime", m.utime},
               {"fri_state", m.fri_state},
               {"quality", qualityName(m.quality)},
               {"quality_id", m.quality},
               {"answer_rate", m.answer_rate},
               {"latency", m.latency},
               {"jitter", m.jitter},
               {"miss_rate", m.miss_rate},
               {"holding", m.holding},
               {"hold_reason", m.hold_reason},
               {"commands_accepted", m.commands_accepted},
               {"commands_rejected", m.commands_rejected},
               {"commands_stale", m.commands_stale},
               {"commands_clamped", m.commands_clamped},
               {"hold_events", m.hold_events},
               {"ext_torque_trips", m.ext_torque_trips}};
    // nlohmann encodes a NaN as null: a driver without statistics shows no value, not a lie.
    ++state_version_;
    return IngestResult::kState;
  }
  if (channel == channels::kSimWorld) {
    kitt::sim_world_t m;
    if (!decodeBytes(data, size, m) ||
        m.num_distances != static_cast<int64_t>(m.num_links) * m.num_obstacles ||
        !finite(m.human_point) || !finite(m.human_target) || !finite(m.human_force) ||
        !finite(m.part_position) || !finite(m.last_placed) || m.parts_placed < 0) {
      return reject(channel);
    }
    json obstacles = json::array();
    for (const auto& o : m.obstacles) {
      if (!finite(o.p0) || !finite(o.p1) || !std::isfinite(o.radius) || o.radius < 0.0) {
        return reject(channel);
      }
      obstacles.push_back({{"name", o.name},
                           {"kind", o.kind == kitt::sim_obstacle_t::KIND_CAPSULE ? "capsule"
                                                                                 : "sphere"},
                           {"p0", array(o.p0)},
                           {"p1", array(o.p1)},
                           {"radius", o.radius}});
    }
    world_ = {{"type", "world"},
              {"utime", m.utime},
              {"obstacles", obstacles},
              {"link_names", m.link_names},
              {"link_obstacle_distance", m.link_obstacle_distance},
              {"human", {{"active", m.human_active},
                         {"link", m.human_link},
                         {"point", array(m.human_point)},
                         {"target", array(m.human_target)},
                         {"force", array(m.human_force)}}},
              {"gripper", {{"closed", m.gripper_closed != 0},
                           {"part_present", m.part_present != 0},
                           {"part_held", m.part_held != 0},
                           {"part_position", array(m.part_position)},
                           {"parts_placed", m.parts_placed},
                           {"last_placed", array(m.last_placed)},
                           {"missed_grasps", m.missed_grasps}}}};
    ++world_version_;
    return IngestResult::kState;
  }

  // Events.
  json ev = {{"type", "event"}, {"channel", channel}};
  if (channel == channels::kTeachCommand) {
    kitt::teach_command_t m;
    if (!decodeBytes(data, size, m) || !finite(m.param_values)) return reject(channel);
    ev.update({{"utime", m.utime},
               {"sequence", m.sequence},
               {"command", commandName(m.command)},
               {"primitive", m.primitive},
               {"param_names", m.param_names},
               {"param_values", m.param_values}});
  } else if (channel == channels::kTeachReply) {
    kitt::teach_reply_t m;
    if (!decodeBytes(data, size, m)) return reject(channel);
    ev.update({{"utime", m.utime},
               {"sequence", m.sequence},
               {"command", commandName(m.command)},
               {"receiver", m.receiver},
               {"result", m.result == kitt::teach_reply_t::TAKEN     ? "TAKEN"
                          : m.result == kitt::teach_reply_t::REFUSED ? "REFUSED"
                                                                     : "IGNORED"},
               {"reason", m.reason}});
  } else if (channel == channels::kSimPush) {
    kitt::sim_push_t m;
    if (!decodeBytes(data, size, m) || !finite(m.point) || !finite(m.force) ||
        !std::isfinite(m.duration)) {
      return reject(channel);
    }
    ev.update({{"utime", m.utime},
               {"link", m.link},
               {"point", array(m.point)},
               {"force", array(m.force)},
               {"duration", m.duration}});
  } else if (channel == channels::kDemonstration) {
    kitt::demonstration_t m;
    if (!decodeBytes(data, size, m) || !finiteRows(m.position)) return reject(channel);
    ev.update({{"utime", m.utime},
               {"id", m.id},
               {"primitive", m.primitive},
               {"kind", m.kind == kitt::demonstration_t::KIND_REFINEMENT ? "refinement" : "batch"},
               {"base_version", m.base_version},
               {"source", m.source},
               {"num_samples", m.num_samples},
               {"path", pathJson(m.position, limits_.max_path_points)}});
    keepNewest(demonstrations_, ev, limits_.demonstrations);
  } else if (channel == channels::kPrimitive) {
    kitt::primitive_t m;
    if (!decodeBytes(data, size, m) || !finiteRows(m.position)) return reject(channel);
    ev.update({{"utime", m.utime},
               {"name", m.name},
               {"version", m.version},
               {"generation_method", m.generation_method},
               {"duration", m.duration},
               {"log_likelihood", m.log_likelihood},
               {"num_states", m.num_states},
               {"num_samples", m.num_samples},
               {"point_in_link", array(m.point_in_link)},
               {"path", pathJson(m.position, limits_.max_path_points)}});
    keepNewest(primitives_[m.name], ev, limits_.versions_per_primitive);
  } else {  // LEARNER_STATUS
    kitt::learner_status_t m;
    if (!decodeBytes(data, size, m)) return reject(channel);
    json prims = json::array();
    for (const auto& p : m.primitives) {
      prims.push_back({{"name", p.name},
                       {"version", p.version},
                       {"num_demonstrations", p.num_demonstrations},
                       {"queue_length", p.queue_length},
                       {"last_update_duration", p.last_update_duration},
                       {"log_likelihood", p.log_likelihood},
                       {"errors", p.errors},
                       {"last_error", p.last_error}});
    }
    learner_ = {{"utime", m.utime}, {"busy", m.busy}, {"event", m.event}, {"primitives", prims}};
    ev.update(learner_);
    ++state_version_;
  }
  // The periodic learner report updates the state; only its named events are kept as events.
  if (channel != channels::kLearnerStatus || !ev.value("event", std::string()).empty()) {
    remember(ev);
  }
  events.push_back(std::move(ev));
  return IngestResult::kEvent;
}

json ConsoleModel::state() const {
  json s = {{"type", "state"},
            {"utime", utime_},
            {"joint_names", joint_names_},
            {"joint_position", status_.value("joint_position", json::array())},
            {"joint_velocity", status_.value("joint_velocity", json::array())},
            {"joint_torque_external", status_.value("joint_torque_external", json::array())},
            {"command", command_.empty() ? json(nullptr) : command_},
            {"controller", ttc_.empty() ? json(nullptr) : ttc_},
            {"mode", ttc_.value("mode", std::string())},
            {"stack_names", ttc_.value("stack_names", json::array())},
            {"weights", ttc_.value("weights", json::array())},
            {"driver", driver_.empty() ? json(nullptr) : driver_},
            {"learner", learner_.empty() ? json(nullptr) : learner_}};
  json counters = extra_counters_;
  counters["decoded"] = decoded_;
  counters["rejected"] = rejected_;
  s["counters"] = counters;
  return s;
}

json ConsoleModel::world() const { return world_; }

json ConsoleModel::hello() const {
  json prims = json::object();
  for (const auto& [name, versions] : primitives_) {
    prims[name] = json(std::vector<json>(versions.begin(), versions.end()));
  }
  return {{"type", "hello"},
          {"robot", {{"urdf", urdf_url_}, {"joint_names", joint_names_}}},
          {"state", state()},
          {"world", world_},
          {"primitives", prims},
          {"demonstrations", std::vector<json>(demonstrations_.begin(), demonstrations_.end())},
          {"events", std::vector<json>(recent_events_.begin(), recent_events_.end())},
          {"operator_params", operatorParamsJson()}};
}

}  // namespace kitt::console
