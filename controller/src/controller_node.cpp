#include "kitt/controller/controller_node.hpp"

#include <algorithm>
#include <exception>

#include "kitt/codec/codec.hpp"
#include "kitt/codec/teach_reply.hpp"
#include "kitt/controller/controller_codec.hpp"
#include "kitt/core/channels.hpp"

namespace kitt::controller {

namespace {

// GRIPPER_COMMAND repeats its state this often (robot time, µs) besides every change.
constexpr int64_t kGripperRepeatUs = 100'000;

void copy3(const core::Vector3& v, double out[3]) {
  for (int i = 0; i < 3; ++i) out[i] = v(i);
}

}  // namespace

ControllerNode::ControllerNode(lcm::LCM& lcm, Controller& controller,
                               const ControllerNodeConfig& config)
    : lcm_(lcm), controller_(controller), n_(controller.model().numJoints()),
      arm_(config.channels), command_delay_us_(std::llround(config.command_delay * 1e6)) {
  channels::validate(arm_, "kitt-controller");
  if (!(config.command_delay >= 0.0 && config.command_delay <= 10.0)) {
    throw core::ConfigError("kitt-controller: --command-delay = " +
                            std::to_string(config.command_delay) +
                            " s is invalid: expected [0, 10] s");
  }
  status_.resize(n_);
  out_.command.resize(n_);
  buffer_.resize(4096);
  // TTC_STATUS fields whose size never changes: set once.
  ttc_msg_.num_stacks = kNumStacks;
  ttc_msg_.stack_names.resize(kNumStacks);
  ttc_msg_.weights.assign(kNumStacks, 0.0);
  for (int i = 0; i < kNumStacks; ++i) {
    ttc_msg_.stack_names[static_cast<size_t>(i)] = stackName(i);
  }
  impedance_msg_.control_strategy = kitt::lwr_impedance_command_t::STRATEGY_JOINT_IMPEDANCE;
  impedance_msg_.num_joints = n_;
  impedance_msg_.stiffness.assign(static_cast<size_t>(n_), 0.0);
  impedance_msg_.damping.assign(static_cast<size_t>(n_), 0.0);
  impedance_msg_.torque.assign(static_cast<size_t>(n_), 0.0);
  ttc_msg_.num_joints = n_;
  ttc_msg_.tau_bias.assign(static_cast<size_t>(n_), 0.0);
  ttc_msg_.contact_threshold.assign(static_cast<size_t>(n_), 0.0);
  ttc_msg_.contact_link.reserve(64);
  ttc_msg_.ns_link.reserve(64);
  ttc_msg_.primitive.reserve(64);
  // DEMONSTRATION: room for the longest recording, so that the status handler that ends a
  // recording or a corrected execution publishes it without allocating.
  codec::reserveDemonstration(controller.model(), controller.state().rec_q.size(), demo_msg_);
  buffer_.resize(std::max(buffer_.size(), static_cast<size_t>(demo_msg_.getEncodedSize())));
  demo_views_.resize(static_cast<size_t>(controller.maxDemonstrations()));
  // Raw subscriptions: decode ourselves into preallocated members (a typed subscription
  // prints on decode errors and decodes into a fresh object).
  sub_status_ = lcm_.subscribe(arm_.status, &ControllerNode::onStatus, this);
  sub_primitive_ = lcm_.subscribe(channels::kPrimitive, &ControllerNode::onPrimitive, this);
  sub_command_ = lcm_.subscribe(channels::kTeachCommand, &ControllerNode::onTeachCommand, this);
  sub_learner_ = lcm_.subscribe(channels::kLearnerStatus, &ControllerNode::onLearnerStatus, this);
  // Keep only recent statuses under udpm if the loop ever falls behind.
  sub_status_->setQueueCapacity(4);
  // A (re)started controller has no primitive: ask the learner for its newest versions.
  requestPrimitives("start");
}

ControllerNode::~ControllerNode() {
  lcm_.unsubscribe(sub_status_);
  lcm_.unsubscribe(sub_primitive_);
  lcm_.unsubscribe(sub_command_);
  lcm_.unsubscribe(sub_learner_);
}

template <typename Msg>
void ControllerNode::publish(const char* channel, const Msg& msg) {
  const int size = msg.getEncodedSize();
  if (static_cast<size_t>(size) > buffer_.size()) buffer_.resize(static_cast<size_t>(size));
  const int written = msg.encode(buffer_.data(), 0, size);
  if (written == size) lcm_.publish(channel, buffer_.data(), static_cast<unsigned>(size));
}

void ControllerNode::onStatus(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  ++stats_.statuses;
  // Not status_msg_.decode(): it keeps the previous message's array when a count is 0
  // (codec.hpp).
  if (!codec::decodeStatusBytes(rbuf->data, rbuf->data_size, status_msg_)) {
    ++stats_.undecodable;
    return;
  }
  const codec::DecodeStatus decoded = codec::decodeStatus(status_msg_, n_, status_);
  const bool valid = decoded == codec::DecodeStatus::kOk;
  if (valid && answered(status_msg_.utime)) {
    ++stats_.duplicate_statuses;
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const StepStatus result = valid
                                ? controller_.step(status_, out_)
                                : controller_.holdStep(status_msg_.utime, out_);
  const auto t1 = std::chrono::steady_clock::now();
  if (result == StepStatus::kUninitialized) return;
  const int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
  stats_.last_step_ns = ns;
  stats_.max_step_ns = std::max(stats_.max_step_ns, ns);
  if (static_cast<double>(ns) * 1e-9 > controller_.params().step_budget) ++stats_.overruns;
  if (first_status_utime_ < 0) first_status_utime_ = status_msg_.utime;
  if (status_msg_.utime - first_status_utime_ < command_delay_us_) {
    ++stats_.commands_withheld;
    return;
  }
  // The gripper before the joint command: a lockstep sim applies it before its next step.
  if (!gripper_published_ || out_.gripper_closed != gripper_msg_.closed ||
      out_.command.utime - gripper_utime_ >= kGripperRepeatUs) {
    gripper_msg_.utime = out_.command.utime;
    gripper_msg_.closed = out_.gripper_closed;
    gripper_msg_.changes = out_.gripper_changes;
    publish(channels::kGripperCommand, gripper_msg_);
    gripper_published_ = true;
    gripper_utime_ = out_.command.utime;
  }
  codec::encodeCommand(out_.command, command_msg_);
  publish(arm_.command.c_str(), command_msg_);
  if (out_.impedance) {
    // Joint impedance for kitt-fri in strategy 30, answering the same status.
    impedance_msg_.utime = out_.command.utime;
    for (int j = 0; j < n_; ++j) {
      const auto k = static_cast<size_t>(j);
      impedance_msg_.stiffness[k] = out_.stiffness;
      impedance_msg_.damping[k] = out_.damping;
      impedance_msg_.torque[k] = out_.impedance_torque(j);
    }
    publish(arm_.impedance_command.c_str(), impedance_msg_);
  }
  ++stats_.commands_published;
  // Only a valid status counts as answered: bad copies keep being answered with the hold.
  has_answered_ = valid;
  answered_utime_ = status_msg_.utime;
  if (++decimation_count_ >= controller_.params().status_decimation) {
    decimation_count_ = 0;
    publishStatus();
  }
  if (out_.demonstrations_ready) publishDemonstrations();
}

void ControllerNode::publishStatus() {
  kitt::ttc_status_t& m = ttc_msg_;
  m.utime = out_.command.utime;
  m.mode = static_cast<int8_t>(out_.mode);
  m.last_command_sequence = controller_.lastCommandSequence();
  for (int i = 0; i < kNumStacks; ++i) m.weights[static_cast<size_t>(i)] = out_.weights(i);
  m.desired_stack = static_cast<int8_t>(out_.desired_stack);
  copy3(out_.contact.f_W, m.force_external);
  m.force_norm = out_.force_norm;
  if (out_.contact.in_contact && out_.contact.body >= 0) {
    m.contact_link = controller_.model().bodyName(out_.contact.body);
  } else {
    m.contact_link.clear();
  }
  copy3(out_.contact.p_WC, m.contact_point);
  copy3(out_.ee_desired, m.ee_position_desired);
  copy3(out_.ee_measured, m.ee_position_measured);
  m.ee_position_error = out_.ee_error;
  copy3(out_.ee_primitive, m.ee_position_primitive);
  m.ee_primitive_error = out_.ee_primitive_error;
  copy3(out_.ori_error, m.ee_orientation_error);
  if (out_.ns_active && out_.ns_body >= 0) {
    m.ns_link = controller_.model().bodyName(out_.ns_body);
  } else {
    m.ns_link.clear();
  }
  copy3(out_.ns_desired, m.ns_point_desired);
  copy3(out_.ns_measured, m.ns_point_measured);
  m.ns_error = out_.ns_error;
  const PrimitiveTrajectory* p = controller_.executing();
  if (p != nullptr) {
    m.primitive = p->name;
    m.primitive_version = p->version;
  } else {
    m.primitive.clear();
    m.primitive_version = 0;
  }
  m.execution_time = out_.execution_time;
  m.step_time_ns = stats_.last_step_ns;
  m.overruns = stats_.overruns;
  m.rejected_inputs = controller_.counters().rejected_inputs + stats_.undecodable +
                      controller_.counters().rejected_commands +
                      controller_.counters().rejected_primitives;
  m.limited_steps = controller_.counters().limited_steps;
  const TaskState& ts = controller_.state().tasks;
  m.taring = ts.tare.active;
  for (int j = 0; j < n_; ++j) {
    m.tau_bias[static_cast<size_t>(j)] = ts.tare.bias(j);
    m.contact_threshold[static_cast<size_t>(j)] = ts.force.torque_threshold(j);
  }
  m.tares = static_cast<int32_t>(ts.tare.count);
  m.tare_failures = static_cast<int32_t>(ts.tare.failures);
  publish(channels::kTtcStatus, m);
}

void ControllerNode::publishDemonstrations() {
  try {
    const int count = controller_.pendingDemonstrations(demo_views_.data(),
                                                        static_cast<int>(demo_views_.size()));
    for (int i = 0; i < count; ++i) {
      codec::encodeDemonstration(demo_views_[static_cast<size_t>(i)], demo_msg_);
      publish(channels::kDemonstration, demo_msg_);
      ++stats_.demonstrations_published;
    }
    controller_.clearDemonstrations();
  } catch (const std::exception&) {
    ++stats_.handler_errors;
  }
}

void ControllerNode::onPrimitive(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
  try {
    if (primitive_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      ++stats_.undecodable;
      return;
    }
    ++stats_.primitives_received;
    if (!setPrimitive(controller_, primitive_msg_)) {
      // Not asked for again: the learner would only send the same version.
      int& rejected = rejected_versions_[primitive_msg_.name];
      rejected = std::max(rejected, primitive_msg_.version);
    }
  } catch (const std::exception&) {
    ++stats_.handler_errors;
  }
}

void ControllerNode::requestPrimitives(const std::string& reason) {
  kitt::primitive_request_t request;
  request.utime = std::max<int64_t>(0, controller_.state().last_utime);
  request.requester = kReceiver;
  request.reason = reason;
  publish(channels::kPrimitiveRequest, request);
  last_request_utime_ = controller_.state().last_utime;
  ++stats_.primitive_requests;
}

void ControllerNode::onLearnerStatus(const lcm::ReceiveBuffer* rbuf,
                                     const std::string& /*channel*/) {
  try {
    // Another process's status, not an input of the controller: a bad one is skipped, not
    // counted in rejected_inputs.
    if (learner_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    std::string missing;
    for (const kitt::learner_primitive_status_t& p : learner_msg_.primitives) {
      if (p.version <= 0) continue;
      const auto rejected = rejected_versions_.find(p.name);
      if (rejected != rejected_versions_.end() && rejected->second >= p.version) continue;
      int have = 0;
      for (const PrimitiveTrajectory& t : controller_.state().library) {
        if (t.name == p.name) have = t.version;
      }
      if (have < p.version) {
        missing = p.name + " v" + std::to_string(p.version);
        break;
      }
    }
    if (missing.empty()) return;
    // At most once per second of robot time (LEARNER_STATUS also comes after every event).
    const int64_t now = controller_.state().last_utime;
    if (now >= 0 && last_request_utime_ >= 0 && now - last_request_utime_ < kRequestPeriodUs) {
      return;
    }
    requestPrimitives("LEARNER_STATUS lists " + missing);
  } catch (const std::exception&) {
    ++stats_.handler_errors;
  }
}

void ControllerNode::onTeachCommand(const lcm::ReceiveBuffer* rbuf,
                                    const std::string& /*channel*/) {
  try {
    if (teach_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      ++stats_.undecodable;
      return;
    }
    ++stats_.commands_received;
    if (const kitt::teach_reply_t* previous = replies_.find(teach_msg_)) {
      // A resend of a command already answered: the same reply, no second action.
      ++stats_.repeated_commands;
      publish(channels::kTeachReply, *previous);
      return;
    }
    std::string reason;
    const CommandResult result = applyCommand(controller_, teach_msg_, &reason);
    const bool learners = teach_msg_.command == kitt::teach_command_t::FIT ||
                          teach_msg_.command == kitt::teach_command_t::RESET;
    if (learners) return;  // the learner answers these
    int8_t answer = kitt::teach_reply_t::TAKEN;
    if (result == CommandResult::kRejected || result == CommandResult::kBadParam) {
      answer = kitt::teach_reply_t::REFUSED;
    } else if (result == CommandResult::kIgnored) {
      answer = kitt::teach_reply_t::IGNORED;
    }
    std::vector<std::string> params;
    if (teach_msg_.command == kitt::teach_command_t::SET_PARAMS) {
      TeachCommand command;
      if (codec::decodeTeachCommand(teach_msg_, command)) {
        params = ownParams(controller_.params(), command);
      }
    }
    const kitt::teach_reply_t reply =
        codec::makeReply(teach_msg_, kReceiver, answer, reason,
                         std::max<int64_t>(0, controller_.state().last_utime), params);
    replies_.add(teach_msg_, reply);
    publish(channels::kTeachReply, reply);
    ++stats_.replies_published;
  } catch (const std::exception&) {
    ++stats_.handler_errors;
  }
}

}  // namespace kitt::controller
