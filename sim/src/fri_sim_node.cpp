#include "kitt/sim/fri_sim_node.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/fri/protocol.hpp"
#include "kitt/fri/udp.hpp"

namespace kitt::sim {

namespace {

fri::EmulatorConfig emulatorConfig(const FriSimConfig& c) {
  try {
    (void)fri::Endpoint::parse(c.remote);
  } catch (const core::ConfigError& e) {
    throw core::ConfigError("--fri '" + c.remote +
                            "': expected HOST:PORT (IPv4 or localhost, port 1..65535): " +
                            e.what());
  }
  if (!(c.cycle >= 0.001 && c.cycle <= 0.1)) {
    throw core::ConfigError("--fri-cycle " + std::to_string(c.cycle) +
                            ": must be within 0.001..0.1 s");
  }
  if (!(c.lockstep_timeout > 0)) {
    throw core::ConfigError("--lockstep-timeout " + std::to_string(c.lockstep_timeout) +
                            ": must be > 0 s");
  }
  if (!(c.duration >= 0)) {
    throw core::ConfigError("--duration " + std::to_string(c.duration) + ": must be >= 0 s");
  }
  if (!(c.burst_duration > 0)) {
    throw core::ConfigError("--fri-burst-for " + std::to_string(c.burst_duration) +
                            ": must be > 0 s");
  }
  fri::EmulatorConfig burst;
  burst.faults = c.burst;
  burst.validate();  // the probabilities, named by the emulator
  fri::EmulatorConfig ec;
  ec.remote = c.remote;
  ec.bind_address = c.bind_address;
  ec.cycle = c.cycle;
  ec.lockstep = c.lockstep;
  return ec;
}

int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

FriSimNode::FriSimNode(lcm::LCM& lcm, Simulator& sim, const FriSimConfig& config)
    : lcm_(lcm), config_(config), plant_(sim) {
  const fri::EmulatorConfig ec = emulatorConfig(config_);
  krc_ = std::make_unique<fri::KrcEmulator>(ec, plant_);
  last_state_ = krc_->state();
  sub_push_ = lcm_.subscribe(channels::kSimPush, &FriSimNode::onPush, this);
}

FriSimNode::~FriSimNode() {
  if (sub_push_ != nullptr) lcm_.unsubscribe(sub_push_);
}

void FriSimNode::onPush(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  ++stats_.pushes_received;
  Push p;
  bool ok = push_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
  if (!ok) ++stats_.pushes_undecodable;
  if (ok) {
    const core::Vector3 point(push_msg_.point[0], push_msg_.point[1], push_msg_.point[2]);
    const core::Vector3 force(push_msg_.force[0], push_msg_.force[1], push_msg_.force[2]);
    ok = plant_.simulator().makePush(push_msg_.link, point, force, push_msg_.duration, p);
  }
  // An invalid push still reaches the Simulator, which counts it as rejected (body 0).
  if (!ok) p.body = 0;
  plant_.addPush(p);
}

void FriSimNode::tick() {
  updateBurst();
  krc_->tick();
}

void FriSimNode::updateBurst() {
  const double t = krc_->robotTime();
  bool start = burst_requested_.exchange(false, std::memory_order_relaxed);
  if (config_.burst_at >= 0 && t >= config_.burst_at && stats_.bursts == 0 && !bursting_) {
    start = true;
  }
  if (start && !bursting_) {
    krc_->setFaults(config_.burst);
    bursting_ = true;
    burst_end_ = t + config_.burst_duration;
    ++stats_.bursts;
    if (config_.log_state_changes) {
      std::fprintf(stderr, "kitt-sim: FRI fault burst at robot time %.3f s for %.3f s\n", t,
                   config_.burst_duration);
    }
  } else if (bursting_ && t >= burst_end_) {
    krc_->setFaults(fri::FaultConfig{});
    bursting_ = false;
    if (config_.log_state_changes) {
      std::fprintf(stderr, "kitt-sim: FRI fault burst over at robot time %.3f s\n", t);
    }
  }
}

void FriSimNode::finishCycle(int timeout_ms) {
  if (krc_->answerExpected() && timeout_ms > 0) krc_->awaitAnswer(timeout_ms);
  endCycle();
}

void FriSimNode::endCycle() {
  lcm_.handleTimeout(0);
  if (krc_->state() != last_state_) {
    last_state_ = krc_->state();
    ++stats_.state_changes;
    if (config_.log_state_changes) {
      std::fprintf(stderr, "kitt-sim: FRI state %s at robot time %.3f s\n",
                   fri::toString(last_state_), krc_->robotTime());
    }
  }
}

void FriSimNode::cycle() {
  if (config_.lockstep) {
    tick();
    // With no answer due (the KRC is off or opening) the 1 ms read keeps the loop from
    // spinning.
    krc_->awaitAnswer(krc_->answerExpected()
                          ? std::max(1, static_cast<int>(std::lround(
                                            config_.lockstep_timeout * 1e3)))
                          : 1);
    endCycle();
    return;
  }
  const int64_t period_ns = std::llround(config_.cycle * 1e9);
  const int64_t now = steadyNs();
  if (deadline_ns_ == 0) deadline_ns_ = now;  // the first cycle
  tick();
  deadline_ns_ += period_ns;
  if (now > deadline_ns_ + 100'000'000) deadline_ns_ = now;  // re-synchronise
  // The answer is awaited until the cycle's deadline, rounded up to whole ms (awaitAnswer
  // returns as soon as it arrives; a missing answer may overrun the deadline by < 1 ms).
  const int64_t left_ns = deadline_ns_ - steadyNs();
  finishCycle(left_ns > 0 ? static_cast<int>((left_ns + 999'999) / 1'000'000) : 0);
  const int64_t rest_ns = deadline_ns_ - steadyNs();
  if (rest_ns > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(rest_ns));
}

bool FriSimNode::finished() const {
  return config_.duration > 0 && krc_->robotTime() >= config_.duration;
}

void FriSimNode::run(const std::atomic<bool>& stop) {
  while (!stop.load() && !finished()) cycle();
  const fri::EmulatorStats& st = krc_->stats();
  std::fprintf(stderr,
               "kitt-sim: FRI cycles %lld, answers %lld (on time %lld), missed %lld, "
               "interpolation errors %lld, command entries %lld, cycles in command %lld, "
               "fallbacks %lld, bursts %lld, pushes %lld\n",
               static_cast<long long>(st.cycles), static_cast<long long>(st.answers),
               static_cast<long long>(st.answers_on_time), static_cast<long long>(st.missed),
               static_cast<long long>(st.interpolation_errors),
               static_cast<long long>(st.command_entries),
               static_cast<long long>(st.cycles_in_command),
               static_cast<long long>(st.fallbacks), static_cast<long long>(stats_.bursts),
               static_cast<long long>(stats_.pushes_received));
}

}  // namespace kitt::sim
