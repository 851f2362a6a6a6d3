#include "kitt/sim/sim_node.hpp"

#include <poll.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <thread>

#include "kitt/codec/codec.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"

namespace kitt::sim {

namespace {

using core::idx;

double seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

std::chrono::steady_clock::duration toDuration(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(s));
}

// Exponential average over about 100 samples (the KRC's statistics window).
constexpr double kStatsAlpha = 0.01;

}  // namespace

SimNode::SimNode(lcm::LCM& lcm, Simulator& sim, const SimNodeConfig& config)
    : lcm_(lcm), sim_(sim), config_(config) {
  if (!(config_.rate >= 0.0) || !std::isfinite(config_.rate)) {
    throw core::ConfigError("sim node: rate = " + std::to_string(config_.rate) +
                            ": expected >= 0 (0 = as fast as possible)");
  }
  if (!(config_.lockstep_timeout > 0.0)) {
    throw core::ConfigError("sim node: lockstep_timeout = " +
                            std::to_string(config_.lockstep_timeout) + ": expected > 0 s");
  }
  if (!(config_.republish_period > 0.0)) {
    throw core::ConfigError("sim node: republish_period = " +
                            std::to_string(config_.republish_period) + ": expected > 0 s");
  }
  if (!(config_.duration >= 0.0)) {
    throw core::ConfigError("sim node: duration = " + std::to_string(config_.duration) +
                            ": expected >= 0 s (0 = run until stopped)");
  }
  if (config_.gate && !config_.lockstep) {
    throw core::ConfigError("sim node: gate = true needs lockstep = true (a gate paces lockstep "
                            "steps only)");
  }
  if (config_.fri_state_every < 1 || config_.world_every < 1) {
    throw core::ConfigError("sim node: fri_state_every / world_every must be >= 1, got " +
                            std::to_string(config_.fri_state_every) + " / " +
                            std::to_string(config_.world_every));
  }
  channels::validate(config_.channels, "sim node");
  input_.command.resize(sim_.numJoints());
  sub_command_ = lcm_.subscribe(config_.channels.command, &SimNode::onCommand, this);
  sub_push_ = lcm_.subscribe(channels::kSimPush, &SimNode::onPush, this);
  if (config_.gate) sub_gate_ = lcm_.subscribe(channels::kSimGate, &SimNode::onGate, this);
  sub_cue_ = lcm_.subscribe(channels::kSimCue, &SimNode::onCue, this);
  sub_gripper_ = lcm_.subscribe(channels::kGripperCommand, &SimNode::onGripper, this);
}

SimNode::~SimNode() {
  if (sub_command_ != nullptr) lcm_.unsubscribe(sub_command_);
  if (sub_push_ != nullptr) lcm_.unsubscribe(sub_push_);
  if (sub_gate_ != nullptr) lcm_.unsubscribe(sub_gate_);
  if (sub_cue_ != nullptr) lcm_.unsubscribe(sub_cue_);
  if (sub_gripper_ != nullptr) lcm_.unsubscribe(sub_gripper_);
}

void SimNode::onCue(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  if (cue_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    ++stats_.undecodable;
    return;
  }
  ++stats_.cues_received;
  // Applied between steps, at the sim's current time: under the session's gate that is the
  // same simulated time in every run.
  if (sim_.cue(cue_msg_.name) == 0) {
    ++stats_.cues_unused;
    std::fprintf(stderr, "kitt-sim: cue '%s': no pending interaction waits for it\n",
                 cue_msg_.name.c_str());
  }
}

void SimNode::onGripper(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  if (gripper_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    ++stats_.undecodable;
    return;
  }
  ++stats_.gripper_commands;
  // The controller publishes it before the command of the same step: it takes effect at the
  // sim's current time, before the next step.
  sim_.setGripper(gripper_msg_.closed);
}

void SimNode::onGate(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  // A gate that does not decode is ignored: the sim stays where it is (the safe side).
  if (gate_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    ++stats_.undecodable;
    return;
  }
  ++stats_.gates_received;
  gate_until_ = std::max(gate_until_, gate_msg_.step_until);
}

bool SimNode::gateOpen() const { return !config_.gate || sim_.utime() < gate_until_; }

bool SimNode::finished() const {
  return config_.duration > 0.0 &&
         static_cast<double>(sim_.utime()) >= config_.duration * 1e6 - 0.5;
}

void SimNode::onCommand(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  ++stats_.commands_received;
  // Not command_msg_.decode(): it keeps the previous message's array when a count is 0
  // (codec.hpp).
  if (!codec::decodeCommandBytes(rbuf->data, rbuf->data_size, command_msg_)) {
    ++stats_.undecodable;
    ++input_.rejected;
    return;
  }
  const int64_t t = sim_.utime();
  if (config_.lockstep) {
    if (command_msg_.utime != t || matched_) {
      // A second answer to a re-published status is harmless; anything else is stale.
      if (command_msg_.utime != last_consumed_utime_ && !(matched_ && command_msg_.utime == t)) {
        ++input_.stale;
      }
      return;
    }
    matched_ = true;
    answered_ever_ = true;
    const Clock::duration lat = Clock::now() - status_time_;
    const double lat_s = seconds(lat);
    jitter_ += kStatsAlpha * (std::abs(lat_s - latency_) - jitter_);
    latency_ += kStatsAlpha * (lat_s - latency_);
  }
  const codec::DecodeStatus st = codec::decodeCommand(command_msg_, sim_.numJoints(),
                                                      input_.command);
  if (st != codec::DecodeStatus::kOk) {
    ++input_.rejected;
    input_.has_command = false;
    return;
  }
  input_.has_command = true;
}

void SimNode::onPush(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  ++stats_.pushes_received;
  Push p;
  bool ok = false;
  try {
    // Malformed bytes make decode() fail (cmake/KittLcmGuard.cmake); only a failed allocation
    // could still throw.
    ok = push_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0;
  } catch (const std::exception&) {
    ok = false;
  }
  if (ok) {
    const core::Vector3 point(push_msg_.point[0], push_msg_.point[1], push_msg_.point[2]);
    const core::Vector3 force(push_msg_.force[0], push_msg_.force[1], push_msg_.force[2]);
    ok = sim_.makePush(push_msg_.link, point, force, push_msg_.duration, p);
  }
  if (!ok) p.body = 0;  // the Simulator counts it as rejected
  if (input_.num_pushes < kMaxPushes) {
    input_.pushes[idx(input_.num_pushes)] = p;
    ++input_.num_pushes;
  }
}

void SimNode::waitForTraffic(Clock::time_point until) {
  const Clock::time_point now = Clock::now();
  if (until <= now) return;
  const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(until - now);
  pollfd pfd{};
  pfd.fd = lcm_.getFileno();
  pfd.events = POLLIN;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(left.count() / 1000000000);
  ts.tv_nsec = static_cast<long>(left.count() % 1000000000);
  ppoll(&pfd, 1, &ts, nullptr);
}

void SimNode::drain() {
  while (lcm_.handleTimeout(0) > 0) {
  }
}

void SimNode::publishStatus() {
  codec::encodeStatus(sim_.output().status, status_msg_);
  lcm_.publish(config_.channels.status, &status_msg_);
  ++stats_.statuses_published;
  last_publish_ = Clock::now();
}

void SimNode::publishFriState() {
  const SimOutput& o = sim_.output();
  kitt::lwr_fri_state_t& m = fri_msg_;
  m.utime = o.status.utime;
  m.fri_state = kitt::lwr_fri_state_t::FRI_STATE_CMD;
  m.quality = kitt::lwr_fri_state_t::QUALITY_PERFECT;
  m.control_mode = sim_.params().mode == ControlMode::kPosition
                       ? kitt::lwr_fri_state_t::CONTROL_POSITION
                       : kitt::lwr_fri_state_t::CONTROL_JNT_IMP;
  m.cycle_time = sim_.params().dt;
  m.answer_rate = answer_rate_;
  m.latency = latency_;
  m.jitter = jitter_;
  m.miss_rate = miss_rate_;
  m.miss_counter = static_cast<int32_t>(std::min<int64_t>(o.counters.misses, INT32_MAX));
  const int n = sim_.numJoints();
  m.drive_power = static_cast<int16_t>((1 << n) - 1);
  m.drive_error = 0;
  m.drive_warning = 0;
  for (int i = 0; i < 6; ++i) m.external_wrench[i] = o.wrench_tip_W(i);
  m.wrench_frame = sim_.model().baseLinkName();
  const core::Vector3 p = o.X_WT.translation();
  const Eigen::Quaterniond qt(o.X_WT.linear());
  for (int i = 0; i < 3; ++i) m.tcp_position[i] = p(i);
  m.tcp_orientation[0] = qt.w();
  m.tcp_orientation[1] = qt.x();
  m.tcp_orientation[2] = qt.y();
  m.tcp_orientation[3] = qt.z();
  m.datagrams_received = 0;
  m.datagrams_rejected = 0;
  m.commands_accepted = o.counters.accepted;
  m.commands_rejected = o.counters.rejected;
  m.commands_stale = o.counters.stale;
  m.commands_guarded = o.counters.guarded;
  m.commands_clamped = o.counters.clamped;
  m.hold_events = o.counters.hold_events;
  m.ext_torque_trips = 0;
  m.datagrams_duplicate = 0;
  m.datagrams_late = 0;
  m.datagrams_lost = 0;
  m.datagrams_implausible = 0;
  m.answers_sent = 0;
  m.resyncs = 0;
  m.commands_received = stats_.commands_received;
  m.commands_far = 0;
  m.commands_step_limited = o.counters.step_limited;
  m.holding = o.holding;
  m.hold_reason = !o.holding ? "following"
                  : o.counters.hold_events > 0 ? "no_fresh_command"
                                               : "not_engaged";
  // The emulated KRL program is in command mode from the start (kitt-fri's handshake values).
  m.krl_request = 0;
  m.krl_status = 20;
  // The simulator takes no LWR_IMPEDANCE_COMMAND: its torque mode is zero stiffness.
  const bool torque = sim_.params().mode == ControlMode::kTorque;
  m.krl_strategy = torque ? 30 : 10;
  m.desired_strategy = m.krl_strategy;
  m.stiffness_min = 0.0;
  m.stiffness_max = 0.0;
  m.damping_max = 0.0;
  m.impedance_received = 0;
  m.impedance_accepted = 0;
  m.impedance_rejected = 0;
  m.impedance_stale = 0;
  m.impedance_guarded = 0;
  m.impedance_clamped = 0;
  m.impedance_rate_limited = 0;
  m.strategy_switches = 0;
  m.sign_check = 0;
  m.sign_check_force = 0.0;
  double max_step = 1e300;
  for (int j = 0; j < n; ++j) {
    max_step = std::min(max_step, sim_.model().jointLimits(j).velocity * sim_.params().dt);
  }
  m.max_step = max_step;
  m.answer_time_max = 0.0;
  lcm_.publish(config_.channels.fri_state, &m);
}

void SimNode::publishWorld() {
  const SimOutput& o = sim_.output();
  const Scenario& sc = sim_.scenario();
  const core::KinematicModel& model = sim_.model();
  kitt::sim_world_t& m = world_msg_;
  m.utime = o.status.utime;
  const int n_obs = static_cast<int>(sc.obstacles.size());
  m.num_obstacles = n_obs;
  m.obstacles.resize(idx(n_obs));
  for (int i = 0; i < n_obs; ++i) {
    const Obstacle& ob = sc.obstacles[idx(i)];
    kitt::sim_obstacle_t& mo = m.obstacles[idx(i)];
    mo.name = ob.name;
    mo.kind = ob.kind == Obstacle::Kind::kSphere ? kitt::sim_obstacle_t::KIND_SPHERE
                                                 : kitt::sim_obstacle_t::KIND_CAPSULE;
    for (int k = 0; k < 3; ++k) {
      mo.p0[k] = ob.p0(k);
      mo.p1[k] = ob.p1(k);
    }
    mo.radius = ob.radius;
  }
  const int n = sim_.numJoints();
  m.num_links = n;
  m.link_names.resize(idx(n));
  m.num_distances = n * n_obs;
  m.link_obstacle_distance.resize(idx(n * n_obs));
  for (int b = 1; b <= n; ++b) {
    m.link_names[idx(b - 1)] = model.bodyName(b);
    for (int i = 0; i < n_obs; ++i) {
      m.link_obstacle_distance[idx((b - 1) * n_obs + i)] = sim_.linkObstacleDistance(b, i);
    }
  }
  const HumanOutput& h = o.human;
  m.human_active = h.active;
  m.human_link = h.active ? sc.interactions[idx(h.interaction)].link : std::string();
  for (int k = 0; k < 3; ++k) {
    m.human_point[k] = h.active ? h.point_W(k) : 0.0;
    m.human_target[k] = h.active ? h.target_W(k) : 0.0;
    m.human_force[k] = h.active ? h.force_W(k) : 0.0;
  }
  if (m.sensing.empty()) m.sensing = sc.sensing.describe();
  const GripperOutput& g = o.gripper;
  m.gripper_closed = g.closed;
  m.part_present = sc.part.present;
  m.part_held = g.part_held;
  m.parts_placed = g.parts_placed;
  m.missed_grasps = g.missed_grasps;
  for (int k = 0; k < 3; ++k) {
    m.part_position[k] = sc.part.present ? g.part_W(k) : 0.0;
    m.last_placed[k] = g.last_placed_W(k);
  }
  lcm_.publish(channels::kSimWorld, &m);
}

void SimNode::logRejections(Clock::time_point now) {
  const int64_t rejected = sim_.output().counters.rejected;
  if (!config_.log_rejections || rejected == logged_rejected_) return;
  if (now - last_log_ < std::chrono::seconds(1)) return;
  std::fprintf(stderr, "kitt-sim: %lld command(s) rejected (wrong size, non-finite or "
                       "undecodable) so far\n",
               static_cast<long long>(rejected));
  logged_rejected_ = rejected;
  last_log_ = now;
}

void SimNode::doStep(Clock::time_point now) {
  const bool answered = input_.has_command || matched_;
  if (!config_.lockstep || answered_ever_) {
    answer_rate_ += kStatsAlpha * ((answered ? 1.0 : 0.0) - answer_rate_);
    miss_rate_ += kStatsAlpha * ((input_.missed ? 1.0 : 0.0) - miss_rate_);
  }
  last_consumed_utime_ = sim_.utime();
  sim_.step(input_);
  ++stats_.steps;
  input_.has_command = false;
  input_.rejected = 0;
  input_.stale = 0;
  input_.missed = false;
  input_.num_pushes = 0;
  matched_ = false;
  status_time_ = now;
  // The world and FRI state of this step go out before its status: whoever reacts to the
  // status (and to what the controller answers) has seen them (one socket each on loopback
  // keeps the order), which a gated session relies on.
  if (stats_.steps % config_.fri_state_every == 0) publishFriState();
  if (stats_.steps % config_.world_every == 0) publishWorld();
  publishStatus();
  logRejections(now);
}

bool SimNode::spinOnce(int max_wait_ms) {
  const Clock::time_point entry = Clock::now();
  if (!started_) {
    started_ = true;
    status_time_ = entry;
    next_step_ = entry;
    last_log_ = entry - std::chrono::seconds(2);
    publishFriState();
    publishWorld();
    publishStatus();
    if (config_.rate > 0.0) next_step_ = entry + toDuration(sim_.params().dt / config_.rate);
  }
  if (finished()) return false;

  // When is the next thing due without traffic?
  Clock::time_point due = entry + std::chrono::milliseconds(std::max(0, max_wait_ms));
  if (config_.lockstep) {
    // Before the first answer: the next re-publication; after it, the miss deadline (a gated
    // sim has none: no deadline but the caller's).
    if (!answered_ever_) {
      due = std::min(due, last_publish_ + toDuration(config_.republish_period));
    } else if (!config_.gate) {
      due = std::min(due, status_time_ + toDuration(config_.lockstep_timeout));
    }
  } else {
    due = config_.rate > 0.0 ? std::min(due, next_step_) : entry;
  }
  if (!matched_ || !gateOpen()) waitForTraffic(due);
  drain();

  const Clock::time_point now = Clock::now();
  if (config_.lockstep) {
    if (matched_ && gateOpen()) {
      doStep(now);
    } else if (!answered_ever_) {
      if (now - last_publish_ >= toDuration(config_.republish_period)) {
        publishStatus();
        ++stats_.republished;
      }
    } else if (!config_.gate && now - status_time_ >= toDuration(config_.lockstep_timeout)) {
      input_.missed = true;
      ++stats_.misses;
      doStep(now);
    }
  } else if (config_.rate <= 0.0) {
    doStep(now);
  } else if (now >= next_step_) {
    doStep(now);
    next_step_ += toDuration(sim_.params().dt / config_.rate);
    // Fell far behind (suspended, overloaded): re-synchronise instead of bursting.
    if (now - next_step_ > std::chrono::milliseconds(100)) next_step_ = now;
  }
  return !finished();
}

void SimNode::run(const std::atomic<bool>& stop) {
  while (!stop.load() && spinOnce(10)) {
  }
}

}  // namespace kitt::sim
