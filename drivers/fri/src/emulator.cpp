#include "kitt/fri/emulator.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "kitt/core/check.hpp"
#include "kitt/fri/conversions.hpp"
#include "kitt/fri/handshake.hpp"

namespace kitt::fri {

namespace {

constexpr int kWindow = 100;

int64_t steadyMicros() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

void requireProbability(const char* field, double p) {
  if (!(p >= 0.0 && p <= 1.0)) {
    throw core::ConfigError(std::string("kitt-krc-emulator: faults.") + field + " = " +
                            std::to_string(p) + " is invalid: expected a probability in [0, 1]");
  }
}

}  // namespace

// ---- SimplePlant ----------------------------------------------------------------------------

SimplePlant::SimplePlant(const JointArray& q0, double time_constant)
    : q_(q0), q_set_(q0), time_constant_(time_constant) {}

void SimplePlant::step(double dt, const JointArray& q_set) {
  q_set_ = q_set;
  const double a = time_constant_ <= 0.0 ? 1.0 : 1.0 - std::exp(-dt / time_constant_);
  for (size_t j = 0; j < q_.size(); ++j) q_[j] += a * (q_set[j] - q_[j]);
}

void SimplePlant::measure(PlantMeasurement& out) const {
  out.q = q_;
  out.tau_ext = tau_ext_;
  // A stiff joint servo: the measured torque is the servo effort plus the external torque.
  for (size_t j = 0; j < q_.size(); ++j) out.tau[j] = 1000.0 * (q_set_[j] - q_[j]) + tau_ext_[j];
}

// ---- configuration --------------------------------------------------------------------------

void EmulatorConfig::validate() const {
  if (!(cycle >= kMinCycle - 1e-12 && cycle <= kMaxCycle + 1e-12)) {
    throw core::ConfigError("kitt-krc-emulator: cycle = " + std::to_string(cycle) +
                            " s is invalid: expected 0.001..0.1 s (friOpen 1..100 ms)");
  }
  for (double v : velocity_limit) {
    if (!(v > 0.0)) throw core::ConfigError("kitt-krc-emulator: velocity_limit must be > 0");
  }
  if (!(krc_step_scale > 0.0)) throw core::ConfigError("kitt-krc-emulator: krc_step_scale must be > 0");
  if (open_delay < 0.0 || krl_poll < 0.0 || drives_on_delay < 0.0) {
    throw core::ConfigError("kitt-krc-emulator: open_delay, krl_poll and drives_on_delay must be >= 0");
  }
  requireProbability("loss", faults.loss);
  requireProbability("delay", faults.delay);
  requireProbability("reorder", faults.reorder);
  requireProbability("duplicate", faults.duplicate);
  requireProbability("corrupt", faults.corrupt);
  requireProbability("truncate", faults.truncate);
  if (faults.max_delay_cycles < 1 || faults.max_delay_cycles > 100) {
    throw core::ConfigError("kitt-krc-emulator: faults.max_delay_cycles = " +
                            std::to_string(faults.max_delay_cycles) + " is invalid: expected 1..100");
  }
}

// ---- KrcEmulator ----------------------------------------------------------------------------

KrcEmulator::KrcEmulator(const EmulatorConfig& config, Plant& plant)
    : config_(config),
      plant_(plant),
      socket_(config.bind_address, config.bind_port),
      remote_(Endpoint::parse(config.remote)),
      rng_(config.faults.seed) {
  config_.validate();
  plant_.measure(measurement_);
  ipo_ = measurement_.q;
  setpoint_ = measurement_.q;
  off_until_cycle_ = std::llround(config_.open_delay / config_.cycle);
  tx_.resize(kMsrSize);
}

void KrcEmulator::setFaults(const FaultConfig& faults) {
  EmulatorConfig c = config_;
  c.faults = faults;
  c.validate();
  config_.faults = faults;
}

void KrcEmulator::restart(int silent_cycles) {
  ++stats_.restarts;
  state_ = State::kOff;
  power_ = 0;
  krl_status_ = 0;
  closed_ = false;
  seq_ = 0;
  time_ = 0.0;
  outstanding_ = false;
  answered_ = false;
  have_answer_ = false;
  request_ = 0;
  requested_strategy_ = 0;
  window_.fill(0);
  consecutive_misses_ = 0;
  quality_ = Quality::kUnacceptable;
  pending_.clear();
  ipo_ = setpoint_;
  off_until_cycle_ = cycle_index_ + std::max(0, silent_cycles);
}

void KrcEmulator::enterMonitor() {
  state_ = State::kMon;
  krl_status_ = kKrlStatusMonitor;
  // The KRL interpolator takes over the set-point: cmdJntPos = set-point, offset 0.
  ipo_ = setpoint_;
}

void KrcEmulator::interpolationError() {
  ++stats_.interpolation_errors;
  enterMonitor();
  power_ = 0;
}

void KrcEmulator::updateQuality() {
  int answered = 0;
  double latency_sum = 0.0;
  for (int i = 0; i < kWindow; ++i) {
    if (window_[static_cast<size_t>(i)] != 0) {
      ++answered;
      latency_sum += latency_[static_cast<size_t>(i)];
    }
  }
  const double rate = static_cast<double>(answered) / kWindow;
  const double latency = answered > 0 ? latency_sum / answered : 0.0;
  const bool fast = config_.lockstep || latency <= 0.5 * config_.cycle;
  const bool in_time = config_.lockstep || latency <= config_.cycle;
  if (rate >= 0.98 && consecutive_misses_ == 0 && fast) {
    quality_ = Quality::kPerfect;
  } else if (rate >= 0.90 && consecutive_misses_ <= 2 && in_time) {
    quality_ = Quality::kOk;
  } else if (rate >= 0.70 && consecutive_misses_ < 5) {
    quality_ = Quality::kBad;
  } else {
    quality_ = Quality::kUnacceptable;
  }
  double jitter = 0.0;
  for (int i = 0; i < kWindow; ++i) {
    if (window_[static_cast<size_t>(i)] != 0) jitter += std::fabs(latency_[static_cast<size_t>(i)] - latency);
  }
  msr_.intf.stat.answer_rate = static_cast<float>(rate);
  msr_.intf.stat.miss_rate = static_cast<float>(1.0 - rate);
  msr_.intf.stat.latency = static_cast<float>(latency);
  msr_.intf.stat.jitter = static_cast<float>(answered > 0 ? jitter / answered : 0.0);
  msr_.intf.stat.miss_counter = static_cast<uint32_t>(stats_.missed);
}

void KrcEmulator::finishCycle() {
  if (!outstanding_) return;
  window_[static_cast<size_t>(window_pos_)] = answered_ ? 1 : 0;
  latency_[static_cast<size_t>(window_pos_)] = answered_ ? last_latency_ : 0.0;
  window_pos_ = (window_pos_ + 1) % kWindow;
  if (answered_) {
    consecutive_misses_ = 0;
  } else {
    ++stats_.missed;
    ++consecutive_misses_;
  }
  updateQuality();
  if (state_ == State::kCmd && quality_ == Quality::kUnacceptable) {
    ++stats_.fallbacks;
    enterMonitor();
  }
  outstanding_ = false;
}

void KrcEmulator::runKrl() {
  switch (state_) {
    case State::kOff:
      if (!closed_ && cycle_index_ >= off_until_cycle_) {
        state_ = State::kMon;  // friOpen
        krl_status_ = kKrlStatusMonitor;
        // A fresh interface has no statistics yet: quality ramps up from UNACCEPTABLE.
        window_.fill(0);
      }
      return;
    case State::kMon:
      if (request_ == kRequestClose) {
        state_ = State::kOff;
        krl_status_ = kKrlStatusClosed;
        closed_ = true;
        return;
      }
      if (request_ == kRequestStart && requested_strategy_ == kKrlStrategyPosition &&
          quality_ == Quality::kPerfect && have_answer_) {
        for (int j = 0; j < kNumJoints; ++j) {
          if (std::fabs(last_jnt_pos_[static_cast<size_t>(j)] - setpoint_[static_cast<size_t>(j)]) >
              config_.start_tolerance) {
            interpolationError();
            return;
          }
        }
        state_ = State::kCmd;  // friStart
        krl_status_ = kKrlStatusCommand;
        drives_on_cycle_ = cycle_index_ + std::llround(config_.drives_on_delay / config_.cycle);
        ++stats_.command_entries;
      }
      return;
    case State::kCmd:
      if (request_ == kRequestStop) enterMonitor();  // friStop
      if (request_ == kRequestClose) {
        enterMonitor();
        state_ = State::kOff;
        krl_status_ = kKrlStatusClosed;
        closed_ = true;
      }
      return;
    case State::kInvalid:
      return;
  }
}

void KrcEmulator::buildMeasurement() {
  MsrData& m = msr_;
  stampMeasurementHeader(m, seq_, last_answer_seq_);
  ++seq_;
  m.krl.int_data[kKrlStatusSlot - 1] = krl_status_;
  m.krl.int_data[kKrlStrategySlot - 1] = kKrlStrategyPosition;
  m.intf.timestamp = static_cast<float>(time_);
  m.intf.state = static_cast<uint16_t>(state_);
  m.intf.quality = static_cast<uint16_t>(quality_);
  m.intf.desired_msr_sample_time = static_cast<float>(config_.cycle);
  m.intf.desired_cmd_sample_time = static_cast<float>(config_.cycle);
  m.intf.safety_limits = 1.0f;
  m.robot.power = power_;
  m.robot.control = static_cast<uint16_t>(Control::kPosition);
  m.robot.error = 0;
  m.robot.warning = 0;
  for (float& t : m.robot.temperature) t = 35.0f;
  for (int j = 0; j < kNumJoints; ++j) {
    const auto u = static_cast<size_t>(j);
    m.data.msr_jnt_pos[j] = static_cast<float>(measurement_.q[u]);
    m.data.cmd_jnt_pos[j] = static_cast<float>(ipo_[u]);
    m.data.cmd_jnt_pos_fri_offset[j] = static_cast<float>(setpoint_[u] - ipo_[u]);
    m.data.msr_jnt_trq[j] = static_cast<float>(measurement_.tau[u]);
    m.data.est_ext_jnt_trq[j] = static_cast<float>(measurement_.tau_ext[u]);
    m.data.gravity[j] = 0.0f;
  }
  frameToKuka(measurement_.X_tcp, m.data.msr_cart_pos);
  frameToKuka(measurement_.X_tcp, m.data.cmd_cart_pos);
  frameToKuka(core::Isometry3::Identity(), m.data.cmd_cart_pos_fri_offset);
  wrenchToKuka(measurement_.wrench, m.data.est_ext_tcp_ft);
  jacobianToKuka(measurement_.J, m.data.jacobian);
  for (int i = 0; i < kMassMatrixSize; ++i) m.data.mass_matrix[i] = (i % 8 == 0) ? 1.0f : 0.0f;
  encodeMeasurement(m, std::span<uint8_t, kMsrSize>(tx_.data(), kMsrSize));
}

void KrcEmulator::sendNow(const std::vector<uint8_t>& bytes) {
  socket_.send(bytes, remote_);
  ++stats_.datagrams_sent;
}

void KrcEmulator::sendWithFaults() {
  const FaultConfig& f = config_.faults;
  answer_expected_ = false;
  if (uniform() < f.loss) {
    ++stats_.datagrams_dropped;
  } else {
    std::vector<uint8_t> bytes = tx_;
    bool intact = true;
    if (uniform() < f.corrupt) {
      const int flips = 1 + static_cast<int>(uniform() * 4.0);
      for (int i = 0; i < flips; ++i) {
        const auto at = static_cast<size_t>(uniform() * static_cast<double>(bytes.size()));
        const int bit = static_cast<int>(uniform() * 8.0);
        bytes[std::min(at, bytes.size() - 1)] ^= static_cast<uint8_t>(1u << bit);
      }
      intact = false;
    }
    if (uniform() < f.truncate) {
      bytes.resize(static_cast<size_t>(uniform() * static_cast<double>(kMsrSize - 1)));
      intact = false;
    }
    if (uniform() < f.delay) {
      pending_.push_back({cycle_index_ + 1 + static_cast<int64_t>(uniform() * f.max_delay_cycles), bytes});
    } else if (uniform() < f.reorder) {
      pending_.push_back({cycle_index_ + 1, bytes});  // goes out after the next datagram
    } else {
      sendNow(bytes);
      if (uniform() < f.duplicate) sendNow(bytes);
      answer_expected_ = intact;
    }
  }
  while (!pending_.empty() && pending_.front().release_cycle <= cycle_index_) {
    sendNow(pending_.front().bytes);
    pending_.pop_front();
  }
}

void KrcEmulator::tick() {
  finishCycle();
  ++cycle_index_;
  ++stats_.cycles;
  if (cycle_index_ >= next_krl_cycle_) {
    runKrl();
    next_krl_cycle_ = cycle_index_ + std::max<int64_t>(1, std::llround(config_.krl_poll / config_.cycle));
  }
  if (state_ == State::kCmd) {
    power_ = cycle_index_ >= drives_on_cycle_ ? kAllDrives : 0;
  } else if (state_ == State::kMon) {
    power_ = config_.drives_on_in_monitor ? kAllDrives : 0;
  } else {
    power_ = 0;
  }
  if (state_ == State::kCmd && power_ != 0) ++stats_.cycles_in_command;
  plant_.step(config_.cycle, setpoint_);
  plant_.measure(measurement_);
  answer_expected_ = false;
  if (state_ != State::kOff) {
    buildMeasurement();
    sent_at_us_ = steadyMicros();
    outstanding_ = true;
    answered_ = false;
    answer_arrived_ = false;
    sendWithFaults();
  }
  time_ += config_.cycle;
}

void KrcEmulator::handleAnswer(long length) {
  ++stats_.answers;
  CmdData cmd;
  const size_t view = std::min(static_cast<size_t>(length), rx_.size());
  const bool valid =
      decodeCommand(std::span<const uint8_t>(rx_.data(), view), cmd) == DecodeError::kOk;
  const uint16_t current = static_cast<uint16_t>(seq_ - 1);
  // Lockstep callers stop waiting once the answer to the latest datagram came, lost or not.
  if (valid && outstanding_ && cmd.head.refl_seq_count == current) answer_arrived_ = true;
  if (uniform() < config_.faults.loss) {
    ++stats_.answers_dropped;
    return;
  }
  if (!valid) {
    ++stats_.answers_rejected;
    return;
  }
  if (!outstanding_ || answered_ || cmd.head.refl_seq_count != current) {
    ++stats_.answers_late;
    return;
  }
  answered_ = true;
  ++stats_.answers_on_time;
  last_latency_ = static_cast<double>(steadyMicros() - sent_at_us_) * 1e-6;
  last_answer_seq_ = cmd.head.send_seq_count;
  request_ = cmd.krl.int_data[kKrlRequestSlot - 1];
  requested_strategy_ = cmd.krl.int_data[kKrlStrategySlot - 1];
  for (int j = 0; j < kNumJoints; ++j) {
    last_jnt_pos_[static_cast<size_t>(j)] = static_cast<double>(cmd.cmd.jnt_pos[j]);
  }
  have_answer_ = true;
  if (state_ != State::kCmd || power_ == 0) return;  // the KRC ignores jntPos then
  double ratio = 0.0;
  for (int j = 0; j < kNumJoints; ++j) {
    const auto u = static_cast<size_t>(j);
    const double step = std::fabs(last_jnt_pos_[u] - setpoint_[u]);
    ratio = std::max(ratio, step / (config_.velocity_limit[u] * config_.cycle));
  }
  if (ratio > config_.krc_step_scale + 1e-6) {
    interpolationError();
    return;
  }
  stats_.max_step_ratio = std::max(stats_.max_step_ratio, ratio);
  for (int j = 0; j < kNumJoints; ++j) {
    const auto u = static_cast<size_t>(j);
    stats_.max_step[u] = std::max(stats_.max_step[u], std::fabs(last_jnt_pos_[u] - setpoint_[u]));
    setpoint_[u] = last_jnt_pos_[u];
  }
}

bool KrcEmulator::awaitAnswer(int timeout_ms) {
  const int64_t deadline = steadyMicros() + static_cast<int64_t>(timeout_ms) * 1000;
  while (true) {
    Endpoint from;
    long n = 0;
    while ((n = socket_.receive(rx_, from)) >= 0) handleAnswer(n);
    if (answered_ || answer_arrived_ || !outstanding_) return answered_;
    const int64_t left = deadline - steadyMicros();
    if (left <= 0 || !socket_.waitMicros(left)) return answered_;
  }
}

void KrcEmulator::run(double duration, const std::atomic<bool>* stop) {
  const auto period_us = static_cast<int64_t>(std::llround(config_.cycle * 1e6));
  const int64_t start = steadyMicros();
  int64_t next = start;
  while (true) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) return;
    if (duration > 0.0 && static_cast<double>(next - start) * 1e-6 >= duration) return;
    tick();
    next += period_us;
    // Poll for answers until the next cycle's deadline (the KRC's isochronous schedule).
    while (true) {
      Endpoint from;
      long n = 0;
      while ((n = socket_.receive(rx_, from)) >= 0) handleAnswer(n);
      const int64_t left = next - steadyMicros();
      if (left <= 0) break;
      socket_.waitMicros(left);
    }
  }
}

}  // namespace kitt::fri
