#include "kitt/harness/bus_monitor.hpp"

#include <algorithm>
#include <chrono>

#include "kitt/core/channels.hpp"

namespace kitt::harness {

namespace {

using Clock = std::chrono::steady_clock;

template <typename Msg>
bool decodeInto(const lcm::ReceiveBuffer* rbuf, Msg& out) {
  return out.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
}

}  // namespace

// --- BusMonitor -----------------------------------------------------------------------------

BusMonitor::BusMonitor(lcm::LCM& lcm, unsigned which) {
  if ((which & kStatus) != 0) {
    lcm.subscribe(channels::kLwrStatus, &BusMonitor::onStatus, this)->setQueueCapacity(10000);
  }
  if ((which & kCommand) != 0) {
    lcm.subscribe(channels::kLwrCommand, &BusMonitor::onCommand, this)->setQueueCapacity(10000);
  }
  if ((which & kTtc) != 0) {
    lcm.subscribe(channels::kTtcStatus, &BusMonitor::onTtc, this)->setQueueCapacity(10000);
  }
  if ((which & kFriState) != 0) lcm.subscribe(channels::kLwrFriState, &BusMonitor::onFriState, this);
  if ((which & kLearner) != 0) lcm.subscribe(channels::kLearnerStatus, &BusMonitor::onLearner, this);
  if ((which & kPrimitives) != 0) lcm.subscribe(channels::kPrimitive, &BusMonitor::onPrimitive, this);
  if ((which & kDemonstrations) != 0) {
    lcm.subscribe(channels::kDemonstration, &BusMonitor::onDemonstration, this);
  }
}

bool BusMonitor::ignored(const lcm::ReceiveBuffer* rbuf) const {
  return ignore && ignore(rbuf->data, rbuf->data_size);
}

int BusMonitor::primitiveVersion(const std::string& name) const {
  int v = 0;
  for (const auto& p : primitives) {
    if (p.name == name) v = std::max(v, static_cast<int>(p.version));
  }
  return v;
}

int BusMonitor::learnerVersion(const std::string& name) const {
  for (const auto& p : learner.primitives) {
    if (p.name == name) return p.version;
  }
  return 0;
}

int BusMonitor::learnerQueue(const std::string& name) const {
  for (const auto& p : learner.primitives) {
    if (p.name == name) return p.queue_length;
  }
  return 0;
}

bool BusMonitor::learnerSaid(const std::string& text) const {
  for (const auto& e : learner_events) {
    if (e.find(text) != std::string::npos) return true;
  }
  return false;
}

std::string BusMonitor::summary() const {
  std::string out = "bus: " + std::to_string(statuses) + " LWR_STATUS (last utime " +
                    std::to_string(status.utime) + "), " + std::to_string(commands) +
                    " LWR_COMMAND, " + std::to_string(ttcs) + " TTC_STATUS (mode " +
                    std::to_string(ttc.mode) + "), " + std::to_string(learner_statuses) +
                    " LEARNER_STATUS, " + std::to_string(primitives.size()) + " PRIMITIVE, " +
                    std::to_string(demonstrations.size()) + " DEMONSTRATION, " +
                    std::to_string(undecodable) + " undecodable\n";
  const size_t first = learner_events.size() > 10 ? learner_events.size() - 10 : 0;
  for (size_t i = first; i < learner_events.size(); ++i) out += "  learner: " + learner_events[i] + "\n";
  return out;
}

void BusMonitor::onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, status)) {
    ++undecodable;
    return;
  }
  ++statuses;
  if (on_status) on_status(status);
}

void BusMonitor::onCommand(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, command)) {
    ++undecodable;
    return;
  }
  ++commands;
  if (on_command) on_command(command);
}

void BusMonitor::onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, ttc)) {
    ++undecodable;
    return;
  }
  ++ttcs;
  if (on_ttc) on_ttc(ttc);
}

void BusMonitor::onFriState(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, fri_state)) {
    ++undecodable;
    return;
  }
  ++fri_states;
  if (on_fri_state) on_fri_state(fri_state);
}

void BusMonitor::onLearner(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  if (!decodeInto(rbuf, learner)) {
    ++undecodable;
    return;
  }
  ++learner_statuses;
  if (!learner.event.empty()) learner_events.push_back(learner.event);
  if (on_learner) on_learner(learner);
}

void BusMonitor::onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  kitt::primitive_t p;
  if (!decodeInto(rbuf, p)) {
    ++undecodable;
    return;
  }
  primitives.push_back(std::move(p));
  if (on_primitive) on_primitive(primitives.back());
}

void BusMonitor::onDemonstration(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (ignored(rbuf)) return;
  kitt::demonstration_t d;
  if (!decodeInto(rbuf, d)) {
    ++undecodable;
    return;
  }
  demonstrations.push_back(std::move(d));
  if (on_demonstration) on_demonstration(demonstrations.back());
}

bool waitFor(lcm::LCM& lcm, const std::function<bool()>& done, double timeout_s,
             const std::function<bool()>& abort, const std::function<void()>& each) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (Clock::now() > deadline) return false;
    if (abort && abort()) return done();
    if (each) each();
    lcm.handleTimeout(each ? 1 : 5);
  }
  return true;
}

}  // namespace kitt::harness
