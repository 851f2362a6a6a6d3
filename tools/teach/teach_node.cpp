#include "teach_node.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/teach_command_t.hpp"

namespace kitt::teach {

namespace {

using Clock = std::chrono::steady_clock;

template <typename Msg>
bool decode(const lcm::ReceiveBuffer* rbuf, Msg& msg) {
  return msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
}

}  // namespace

int32_t newSequence() {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
  const uint64_t mixed = static_cast<uint64_t>(ms) * uint64_t{1000003} + static_cast<uint64_t>(::getpid());
  return static_cast<int32_t>(mixed & uint64_t{0x7fffffff});
}

TeachNode::TeachNode(lcm::LCM& lcm, const channels::ArmChannels& arm) : lcm_(lcm) {
  channels::validate(arm, "kitt-teach");
  subs_.push_back(lcm_.subscribe(channels::kTeachReply, &TeachNode::onReply, this));
  subs_.push_back(lcm_.subscribe(channels::kTtcStatus, &TeachNode::onTtc, this));
  subs_.push_back(lcm_.subscribe(channels::kLearnerStatus, &TeachNode::onLearner, this));
  subs_.push_back(lcm_.subscribe(arm.fri_state, &TeachNode::onFri, this));
  subs_.push_back(lcm_.subscribe(channels::kSimWorld, &TeachNode::onWorld, this));
  subs_.push_back(lcm_.subscribe(arm.status, &TeachNode::onStatus, this));
  subs_.push_back(lcm_.subscribe(channels::kPrimitive, &TeachNode::onPrimitive, this));
  for (lcm::Subscription* s : subs_) s->setQueueCapacity(100);
}

TeachNode::~TeachNode() {
  for (lcm::Subscription* s : subs_) lcm_.unsubscribe(s);
}

void TeachNode::onReply(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  kitt::teach_reply_t r;
  if (decode(rbuf, r) && answers(r, sequence_, command_)) replies_.push_back(r);
}

void TeachNode::onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  kitt::ttc_status_t m;
  if (decode(rbuf, m)) bus_.controller = std::move(m);
}

void TeachNode::onLearner(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  kitt::learner_status_t m;
  if (!decode(rbuf, m)) return;
  if (!m.event.empty()) bus_.learner_last_event = m.event;
  bus_.learner = std::move(m);
}

void TeachNode::onFri(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  kitt::lwr_fri_state_t m;
  if (decode(rbuf, m)) bus_.fri = std::move(m);
}

void TeachNode::onWorld(const lcm::ReceiveBuffer*, const std::string&) { bus_.simulator = true; }

void TeachNode::onStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (!codec::decodeStatusBytes(rbuf->data, rbuf->data_size, status_msg_)) return;
  ++bus_.statuses;
  bus_.status_utime = status_msg_.utime;
  double speed = 0.0;
  for (const double v : status_msg_.joint_velocity_estimated) {
    speed = std::isfinite(v) ? std::max(speed, std::abs(v)) : 1e9;  // NaN: not at rest
  }
  bus_.joint_speed = speed;
}

void TeachNode::poll() {
  for (int k = 0; k < 100000 && lcm_.handleTimeout(0) > 0; ++k) {
  }
}

bool TeachNode::waitFor(const std::function<bool()>& done, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(timeout_s));
  while (!done()) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now())
                          .count();
    if (left <= 0) return done();
    lcm_.handleTimeout(static_cast<int>(std::clamp<int64_t>(left, 0, 100)) + 1);
  }
  return true;
}

void TeachNode::onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  kitt::primitive_t m;
  if (decode(rbuf, m)) bus_.primitives.push_back(std::move(m));
}

Outcome TeachNode::run(const Request& request, int32_t sequence, double timeout_s,
                       double resend_s) {
  const auto start = Clock::now();
  const auto deadline =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  const auto period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(resend_s));
  replies_.clear();
  sent_ = 0;
  const bool command = request.kind == Request::Kind::kCommand;
  kitt::teach_command_t msg;
  if (command) {
    sequence_ = sequence;
    command_ = request.command;
    msg = commandMessage(request, sequence, 0);
  }
  auto done = [&] {
    if (command) return complete(request, replies_);
    if (request.kind == Request::Kind::kStatus) return statusComplete(bus_);
    // primitives: one periodic status (or any) after at least one status was heard.
    return bus_.learner.has_value();
  };
  auto next_send = start;
  while (!done()) {
    const auto now = Clock::now();
    if (now >= deadline) break;
    if (command && now >= next_send) {
      if (sent_ == 0) msg.utime = bus_.status_utime;  // resends are identical copies
      lcm_.publish(channels::kTeachCommand, &msg);
      ++sent_;
      next_send = now + period;
    }
    const auto until = command ? std::min(next_send, deadline) : deadline;
    const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
    lcm_.handleTimeout(static_cast<int>(std::clamp<int64_t>(wait_ms, 0, 1000)) + 1);
  }
  // Dispatch what is already queued (a reply in the same instant as the deadline).
  for (int k = 0; k < 10000 && lcm_.handleTimeout(0) > 0; ++k) {
  }
  const double listened = std::chrono::duration<double>(Clock::now() - start).count();
  switch (request.kind) {
    case Request::Kind::kStatus: return describeStatus(bus_, listened);
    case Request::Kind::kPrimitives: return describePrimitives(bus_, listened);
    case Request::Kind::kCommand: break;
  }
  return decide(request, replies_, timeout_s);
}

}  // namespace kitt::teach
