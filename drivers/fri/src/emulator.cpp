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

void Plant::stepImpedance(double /*dt*/, const JointArray& /*q_set*/,
                          const JointImpedance& /*impedance*/) {
  // Only called when supportsImpedance(), which this default denies: a programmer error.
  const bool models_impedance = false;
  KITT_DEMAND(models_impedance);
}

SimplePlant::SimplePlant(const JointArray& q0, double time_constant, double inertia,
                         double friction)
    : q_(q0), q_set_(q0), time_constant_(time_constant), inertia_(inertia), friction_(friction) {
  KITT_DEMAND(inertia > 0.0 && friction >= 0.0);
}

void SimplePlant::step(double dt, const JointArray& q_set) {
  q_set_ = q_set;
  impedance_ = false;
  const double a = time_constant_ <= 0.0 ? 1.0 : 1.0 - std::exp(-dt / time_constant_);
  for (size_t j = 0; j < q_.size(); ++j) {
    const double q = q_[j] + a * (q_set[j] - q_[j]);
    qd_[j] = dt > 0.0 ? (q - q_[j]) / dt : 0.0;
    q_[j] = q;
  }
}

void SimplePlant::stepImpedance(double dt, const JointArray& q_set,
                                const JointImpedance& impedance) {
  q_set_ = q_set;
  impedance_ = true;
  constexpr double kSubstep = 1e-4;  // s: far below 1 / sqrt(k_max / I) = 16 ms at 5000 Nm/rad
  const int n = std::max(1, static_cast<int>(std::lround(dt / kSubstep)));
  const double h = dt / n;
  for (size_t j = 0; j < q_.size(); ++j) {
    const double k = impedance.stiffness[j];
    const double damping = 2.0 * impedance.damping[j] * std::sqrt(std::max(k, 0.0) * inertia_);
    double motor = 0.0;
    for (int i = 0; i < n; ++i) {
      motor = k * (q_set[j] - q_[j]) - damping * qd_[j] + impedance.torque[j];
      const double qdd = (motor - friction_ * qd_[j] + tau_ext_[j]) / inertia_;
      qd_[j] += h * qdd;
      q_[j] += h * qd_[j];
    }
    tau_motor_[j] = motor;
  }
}

void SimplePlant::measure(PlantMeasurement& out) const {
  out.q = q_;
  out.tau_ext = tau_ext_;
  for (size_t j = 0; j < q_.size(); ++j) {
    // Position control: a stiff joint servo, its effort plus the external torque. Joint
    // impedance: the impedance law's motor torque plus the external torque.
    out.tau[j] = (impedance_ ? tau_motor_[j] : 1000.0 * (q_set_[j] - q_[j])) + tau_ext_[j];
  }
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
  if (strategy != kKrlStrategyPosition && strategy != kKrlStrategyJointImpedance) {
    throw core::ConfigError("kitt-krc-emulator: strategy = " + std::to_string(strategy) +
                            " is invalid: expected 10 (joint position) or 30 (joint impedance)");
  }
  if (!(monitor_stiffness >= 0.0 && monitor_damping >= 0.0 && monitor_damping <= 1.0)) {
    throw core::ConfigError("kitt-krc-emulator: monitor_stiffness must be >= 0 and "
                            "monitor_damping in [0, 1]");
  }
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
  if (config_.strategy == kKrlStrategyJointImpedance && !plant_.supportsImpedance()) {
    throw core::ConfigError("kitt-krc-emulator: strategy = 30 needs a plant that models joint "
                            "impedance (supportsImpedance)");
  }
  strategy_ = config_.strategy;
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
  strategy_ = config_.strategy;  // the KRL program starts again with its initial strategy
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

void KrcEmulator::commandError() {
  ++stats_.command_errors;
  enterMonitor();
  power_ = 0;
}

namespace {

uint32_t flagsOf(int32_t strategy) {
  return strategy == kKrlStrategyJointImpedance ? flags::kJointImpedance : flags::kJntPos;
}

}  // namespace

void KrcEmulator::applyImpedance() {
  const JointImpedance& a = answer_impedance_;
  for (size_t j = 0; j < a.stiffness.size(); ++j) {
    if (!(std::isfinite(a.stiffness[j]) && a.stiffness[j] >= 0.0 &&
          std::isfinite(a.damping[j]) && a.damping[j] >= 0.0 && a.damping[j] <= 1.0 &&
          std::isfinite(a.torque[j]))) {
      commandError();
      return;
    }
  }
  for (size_t j = 0; j < a.stiffness.size(); ++j) {
    stats_.max_stiffness_change =
        std::max(stats_.max_stiffness_change, std::fabs(a.stiffness[j] - impedance_.stiffness[j]));
    stats_.max_damping_change =
        std::max(stats_.max_damping_change, std::fabs(a.damping[j] - impedance_.damping[j]));
    stats_.max_torque_change =
        std::max(stats_.max_torque_change, std::fabs(a.torque[j] - impedance_.torque[j]));
    stats_.min_stiffness = std::min(stats_.min_stiffness, a.stiffness[j]);
    stats_.max_stiffness = std::max(stats_.max_stiffness, a.stiffness[j]);
    stats_.max_abs_torque = std::max(stats_.max_abs_torque, std::fabs(a.torque[j]));
  }
  impedance_ = a;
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
      // $stiffness.strategy changes in monitor mode only, one switch per poll.
      if ((requested_strategy_ == kKrlStrategyPosition ||
           requested_strategy_ == kKrlStrategyJointImpedance) &&
          requested_strategy_ != strategy_) {
        if (requested_strategy_ == kKrlStrategyJointImpedance && !plant_.supportsImpedance()) {
          ++stats_.strategy_refusals;
          return;
        }
        strategy_ = requested_strategy_;
        ++stats_.strategy_changes;
        return;
      }
      if (request_ == kRequestStart && requested_strategy_ == strategy_ &&
          quality_ == Quality::kPerfect && have_answer_) {
        if (last_flags_ != flagsOf(strategy_)) {
          ++stats_.start_refusals;
          return;
        }
        for (int j = 0; j < kNumJoints; ++j) {
          if (std::fabs(last_jnt_pos_[static_cast<size_t>(j)] - setpoint_[static_cast<size_t>(j)]) >
              config_.start_tolerance) {
            interpolationError();
            return;
          }
        }
        state_ = State::kCmd;  // friStart
        krl_status_ = kKrlStatusCommand;
        command_flags_ = last_flags_;
        // The impedance starts from the monitor mode's $STIFFNESS values.
        impedance_.stiffness.fill(config_.monitor_stiffness);
        impedance_.damping.fill(config_.monitor_damping);
        impedance_.torque.fill(0.0);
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
  m.krl.int_data[kKrlStrategySlot - 1] = strategy_;
  m.intf.timestamp = static_cast<float>(time_);
  m.intf.state = static_cast<uint16_t>(state_);
  m.intf.quality = static_cast<uint16_t>(quality_);
  m.intf.desired_msr_sample_time = static_cast<float>(config_.cycle);
  m.intf.desired_cmd_sample_time = static_cast<float>(config_.cycle);
  m.intf.safety_limits = 1.0f;
  m.robot.power = power_;
  m.robot.control = static_cast<uint16_t>(strategy_ == kKrlStrategyJointImpedance
                                               ? Control::kJointImpedance
                                               : Control::kPosition);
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
  if (strategy_ == kKrlStrategyJointImpedance) {
    JointImpedance held;
    const JointImpedance* applied = &impedance_;
    if (state_ != State::kCmd || power_ == 0) {
      // Monitor mode (or drives still off): the KRL program's own $STIFFNESS holds the arm.
      held.stiffness.fill(config_.monitor_stiffness);
      held.damping.fill(config_.monitor_damping);
      applied = &held;
    } else {
      ++stats_.cycles_in_impedance;
    }
    plant_.stepImpedance(config_.cycle, setpoint_, *applied);
  } else {
    plant_.step(config_.cycle, setpoint_);
  }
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
  last_flags_ = cmd.cmd.cmd_flags;
  for (int j = 0; j < kNumJoints; ++j) {
    const auto u = static_cast<size_t>(j);
    last_jnt_pos_[u] = static_cast<double>(cmd.cmd.jnt_pos[j]);
    answer_impedance_.stiffness[u] = static_cast<double>(cmd.cmd.jnt_stiffness[j]);
    answer_impedance_.damping[u] = static_cast<double>(cmd.cmd.jnt_damping[j]);
    answer_impedance_.torque[u] = static_cast<double>(cmd.cmd.add_jnt_trq[j]);
  }
  have_answer_ = true;
  if (state_ != State::kCmd) return;
  // cmdFlags may change in monitor mode only (friRemote).
  if (last_flags_ != command_flags_) {
    commandError();
    return;
  }
  if (power_ == 0) return;  // the KRC ignores the command then
  if (strategy_ == kKrlStrategyJointImpedance) {
    applyImpedance();
    if (state_ != State::kCmd) return;
  }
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
