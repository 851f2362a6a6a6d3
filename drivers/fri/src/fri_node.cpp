#include "kitt/fri/fri_node.hpp"

#include <poll.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/fri/conversions.hpp"

namespace kitt::fri {

namespace {

// Largest encoded lwr_command_t we accept: 8 (hash) + 8 + 4 + 12*8 + 4 + 12*8.
constexpr int kMaxCommandBytes = 8 + 8 + 4 + core::kMaxJoints * 8 + 4 + core::kMaxJoints * 8;
constexpr size_t kPublishBufferBytes = 4096;
// Largest encoded lwr_impedance_command_t we accept: 8 (hash) + 8 + 4 + 4 + 3 * kMaxJoints * 8.
constexpr int kMaxImpedanceBytes = 8 + 8 + 4 + 4 + 3 * core::kMaxJoints * 8;

}  // namespace

int64_t hostTimeMicros() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

void NodeConfig::validate() const {
  if (!(fri_state_rate > 0.0 && fri_state_rate <= 1000.0)) {
    throw core::ConfigError("kitt-fri: fri_state_rate = " + std::to_string(fri_state_rate) +
                            " Hz is invalid: expected (0, 1000]");
  }
  if (wrench_frame.empty()) throw core::ConfigError("kitt-fri: wrench_frame must not be empty");
  kitt::channels::validate(channels, "kitt-fri");
  sign_check.validate();
  if (sign_check.enabled && model == nullptr) {
    throw core::ConfigError("kitt-fri: the sign check needs the arm's model (NodeConfig::model)");
  }
  if (sign_check.enabled && model->numJoints() != kNumJoints) {
    throw core::ConfigError("kitt-fri: the sign check's model has " +
                            std::to_string(model->numJoints()) + " joints: expected 7");
  }
}

FriNode::FriNode(lcm::LCM& lcm, const DriverParams& params, const NodeConfig& config)
    : lcm_(lcm), params_(params), config_(config), socket_(config.bind_address, config.port) {
  params_.validate();
  config_.validate();
  if (!lcm_.good()) throw core::ConfigError("kitt-fri: the LCM instance is not usable (bad URL?)");
  subscription_ = lcm_.subscribe(config_.channels.command, &FriNode::onCommand, this);
  impedance_subscription_ =
      lcm_.subscribe(config_.channels.impedance_command, &FriNode::onImpedance, this);
  impedance_msg_.stiffness.reserve(core::kMaxJoints);
  impedance_msg_.damping.reserve(core::kMaxJoints);
  impedance_msg_.torque.reserve(core::kMaxJoints);
  publish_buffer_.resize(kPublishBufferBytes);
  if (config_.sign_check.enabled) {
    sign_data_ = std::make_unique<core::KinematicData>(*config_.model);
    sign_J_.resize(6, kNumJoints);
    sign_q_.resize(kNumJoints);
    sign_tau_.resize(kNumJoints);
    state_.start_blocked = true;
  }
  command_.resize(kNumJoints);
  fri_state_msg_.wrench_frame = config_.wrench_frame;
  fri_state_msg_.hold_reason.reserve(32);
  // Size every vector once so that the loop only overwrites.
  codec::encodeStatus(output_.status, status_msg_);
}

FriNode::~FriNode() {
  if (subscription_ != nullptr) lcm_.unsubscribe(subscription_);
  if (impedance_subscription_ != nullptr) lcm_.unsubscribe(impedance_subscription_);
}

void FriNode::onImpedance(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  // The generated decode (with kitt's bounds checks, cmake/KittLcmGuard.cmake) on a message whose
  // arrays are emptied first, so a count of 0 cannot leave the previous message's values; the
  // size cap keeps the arrays within the reserved kMaxJoints (no allocation).
  kitt::lwr_impedance_command_t& m = impedance_msg_;
  m.stiffness.clear();
  m.damping.clear();
  m.torque.clear();
  bool ok = false;
  if (static_cast<int>(rbuf->data_size) <= kMaxImpedanceBytes) {
    try {
      ok = m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
    } catch (...) {
      ok = false;
    }
  }
  ok = ok && m.num_joints == kNumJoints && m.stiffness.size() == kNumJoints &&
       m.damping.size() == kNumJoints && m.torque.size() == kNumJoints;
  if (ok) {
    impedance_.utime = m.utime;
    impedance_.strategy = m.control_strategy;
    for (int j = 0; j < kNumJoints; ++j) {
      const auto k = static_cast<size_t>(j);
      impedance_.stiffness(j) = m.stiffness[k];
      impedance_.damping(j) = m.damping[k];
      impedance_.torque(j) = m.torque[k];
    }
  }
  admitImpedance(params_, ok, impedance_, state_);
}

void FriNode::onCommand(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  const auto* data = static_cast<const uint8_t*>(rbuf->data);
  const int size = static_cast<int>(rbuf->data_size);
  // Not command_msg_.decode(): lcm-gen's decode resizes to the announced counts before it checks
  // the bytes (a negative count throws out of the handler, and LCM aborts on the next handle()),
  // and it keeps the previous message's array when a count is 0 (one torque-only command made
  // every later position command a size mismatch). decodeCommandBytes never throws; the size cap
  // keeps the vectors within kMaxJoints.
  const bool decoded = size <= kMaxCommandBytes &&
                       codec::decodeCommandBytes(data, static_cast<size_t>(size), command_msg_);
  if (!decoded) {
    ++state_.counters.commands_received;
    ++state_.counters.commands_rejected;
    return;
  }
  const codec::DecodeStatus ds = codec::decodeCommand(command_msg_, kNumJoints, command_);
  admitCommand(params_, ds, command_, state_);
}

void FriNode::drainLcm() {
  while (lcm_.handleTimeout(0) > 0) {
  }
}

int FriNode::spinOnce(int timeout_ms) {
  pollfd fds[2] = {{socket_.fd(), POLLIN, 0}, {lcm_.getFileno(), POLLIN, 0}};
  const int ready = ::poll(fds, 2, std::max(0, timeout_ms));
  int processed = 0;
  if (ready > 0 && (fds[1].revents & POLLIN) != 0) drainLcm();
  if (ready > 0 && (fds[0].revents & POLLIN) != 0) {
    Endpoint from;
    long n = 0;
    while ((n = socket_.receive(rx_, from)) >= 0) {
      processDatagram(n, from, config_.host_clock ? config_.host_clock() : hostTimeMicros());
      ++processed;
    }
  }
  // Deliver what the datagrams published (memq dispatches in handle()) and commands that
  // arrived meanwhile.
  if (processed > 0) drainLcm();
  return processed;
}

void FriNode::processDatagram(long length, const Endpoint& from, int64_t host_us) {
  const int64_t received_us = hostTimeMicros();
  Counters& c = state_.counters;
  ++c.datagrams_received;
  // An oversized datagram is handed over with the buffer's length, which exceeds 916 bytes, so
  // it is rejected as too long.
  const size_t view = std::min(static_cast<size_t>(length), rx_.size());
  if (decodeMeasurement(std::span<const uint8_t>(rx_.data(), view), msr_) != DecodeError::kOk) {
    ++c.datagrams_rejected;
    return;
  }
  krc_ = from;
  if (config_.sign_check.enabled) {
    // The guided sign check (sign_check.hpp) before the driver decides on friStart.
    for (int j = 0; j < kNumJoints; ++j) {
      sign_q_(j) = static_cast<double>(msr_.data.msr_jnt_pos[j]);
      sign_tau_(j) = params_.ext_torque_sign * static_cast<double>(msr_.data.est_ext_jnt_trq[j]);
    }
    const SignCheckStatus sc =
        signCheckStep(config_.sign_check, *config_.model, *sign_data_, sign_J_, sign_q_,
                      sign_tau_, static_cast<double>(msr_.intf.timestamp), sign_state_);
    state_.start_blocked = sc != SignCheckStatus::kPassed;
  }
  const DriverInput input{host_us, &msr_};
  const StepStatus status = step(params_, input, state_, output_);
  stampCommandHeader(output_.answer, send_seq_, msr_.head.send_seq_count);
  ++send_seq_;  // wraps after 65535, like the KRC's counter
  encodeCommand(output_.answer, tx_);
  if (socket_.send(tx_, from)) {
    ++c.answers_sent;
  } else {
    ++c.send_errors;
  }
  answer_time_max_ =
      std::max(answer_time_max_, static_cast<double>(hostTimeMicros() - received_us) * 1e-6);
  if (status != StepStatus::kAnswered) return;
  publishStatus();
  ++answered_since_fri_state_;
  const double period = std::max(output_.cycle, 1e-3);
  const auto every = std::max<int64_t>(1, std::llround(1.0 / (config_.fri_state_rate * period)));
  const bool changed = output_.fri_state != last_published_state_ ||
                       output_.quality != last_published_quality_ ||
                       output_.hold_reason != last_published_reason_;
  if (changed || answered_since_fri_state_ >= every) publishFriState(msr_, output_.status.utime);
}

void FriNode::publishStatus() {
  codec::encodeStatus(output_.status, status_msg_);
  const int size = status_msg_.encode(publish_buffer_.data(), 0,
                                      static_cast<int>(publish_buffer_.size()));
  if (size > 0) lcm_.publish(config_.channels.status, publish_buffer_.data(), static_cast<unsigned>(size));
}

void FriNode::publishFriState(const MsrData& msr, int64_t utime) {
  kitt::lwr_fri_state_t& m = fri_state_msg_;
  const Counters& c = state_.counters;
  m.utime = utime;
  m.fri_state = static_cast<int8_t>(toState(msr.intf.state));
  m.quality = static_cast<int8_t>(toQuality(msr.intf.quality));
  m.control_mode = static_cast<int8_t>(toControl(msr.robot.control));
  m.cycle_time = static_cast<double>(msr.intf.desired_cmd_sample_time);
  m.answer_rate = static_cast<double>(msr.intf.stat.answer_rate);
  m.latency = static_cast<double>(msr.intf.stat.latency);
  m.jitter = static_cast<double>(msr.intf.stat.jitter);
  m.miss_rate = static_cast<double>(msr.intf.stat.miss_rate);
  m.miss_counter = static_cast<int32_t>(std::min<uint32_t>(msr.intf.stat.miss_counter, INT32_MAX));
  m.drive_power = static_cast<int16_t>(msr.robot.power);
  m.drive_error = static_cast<int16_t>(msr.robot.error);
  m.drive_warning = static_cast<int16_t>(msr.robot.warning);
  const core::Vector6 wrench = params_.ext_torque_sign * wrenchFromKuka(msr.data.est_ext_tcp_ft);
  for (int k = 0; k < 6; ++k) m.external_wrench[k] = wrench(k);
  const core::Isometry3 X = frameFromKuka(msr.data.msr_cart_pos);
  const Eigen::Quaterniond quat(X.linear());
  for (int k = 0; k < 3; ++k) m.tcp_position[k] = X.translation()(k);
  m.tcp_orientation[0] = quat.w();
  m.tcp_orientation[1] = quat.x();
  m.tcp_orientation[2] = quat.y();
  m.tcp_orientation[3] = quat.z();
  m.datagrams_received = c.datagrams_received;
  m.datagrams_rejected = c.datagrams_rejected;
  m.commands_accepted = c.commands_accepted;
  m.commands_rejected = c.commands_rejected;
  m.commands_stale = c.commands_stale;
  m.commands_guarded = c.commands_guarded;
  m.commands_clamped = c.commands_clamped;
  m.hold_events = c.hold_events;
  m.ext_torque_trips = c.ext_torque_trips;
  m.datagrams_duplicate = c.datagrams_duplicate;
  m.datagrams_late = c.datagrams_late;
  m.datagrams_lost = c.datagrams_lost;
  m.datagrams_implausible = c.datagrams_implausible;
  m.answers_sent = c.answers_sent;
  m.resyncs = c.resyncs;
  m.commands_received = c.commands_received;
  m.commands_far = c.commands_far;
  m.commands_step_limited = c.commands_step_limited;
  m.holding = output_.holding;
  m.hold_reason = toString(output_.hold_reason);
  m.krl_request = state_.krl_request;
  m.krl_status = msr.krl.int_data[kKrlStatusSlot - 1];
  m.max_step = output_.max_step;
  m.answer_time_max = answer_time_max_;
  m.krl_strategy = output_.krl_strategy;
  m.desired_strategy = output_.desired_strategy;
  m.stiffness_min = output_.stiffness_min;
  m.stiffness_max = output_.stiffness_max;
  m.damping_max = output_.damping_max;
  m.impedance_received = c.impedance_received;
  m.impedance_accepted = c.impedance_accepted;
  m.impedance_rejected = c.impedance_rejected;
  m.impedance_stale = c.impedance_stale;
  m.impedance_guarded = c.impedance_guarded;
  m.impedance_clamped = c.impedance_clamped;
  m.impedance_rate_limited = c.impedance_rate_limited;
  m.strategy_switches = c.strategy_changes;
  m.sign_check = static_cast<int8_t>(sign_state_.status);
  m.sign_check_force = sign_state_.along;
  const int size = m.encode(publish_buffer_.data(), 0, static_cast<int>(publish_buffer_.size()));
  if (size > 0) lcm_.publish(config_.channels.fri_state, publish_buffer_.data(), static_cast<unsigned>(size));
  answered_since_fri_state_ = 0;
  answer_time_max_ = 0.0;
  last_published_state_ = output_.fri_state;
  last_published_quality_ = output_.quality;
  last_published_reason_ = output_.hold_reason;
}

void FriNode::run(const std::atomic<bool>& stop, double shutdown_timeout) {
  while (!stop.load(std::memory_order_relaxed)) spinOnce(10);
  requestShutdown(state_);
  // Keep answering (holding) until the KRL program has left command mode, so the KRC does not
  // see the link drop while the robot is commanded (TUM kuka_fri's close()).
  const int64_t deadline = hostTimeMicros() + static_cast<int64_t>(shutdown_timeout * 1e6);
  while (hostTimeMicros() < deadline && state_.session_active &&
         toState(msr_.intf.state) == State::kCmd) {
    spinOnce(10);
  }
}

}  // namespace kitt::fri
