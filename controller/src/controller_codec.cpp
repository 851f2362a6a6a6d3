#include "kitt/controller/controller_codec.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace kitt::codec {

namespace {

bool allFinite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

using T = kitt::teach_command_t;
using K = controller::CommandKind;
static_assert(static_cast<int8_t>(K::kTeach) == T::TEACH &&
              static_cast<int8_t>(K::kRecordStart) == T::RECORD_START &&
              static_cast<int8_t>(K::kRecordStop) == T::RECORD_STOP &&
              static_cast<int8_t>(K::kExecute) == T::EXECUTE &&
              static_cast<int8_t>(K::kStop) == T::STOP &&
              static_cast<int8_t>(K::kHome) == T::HOME &&
              static_cast<int8_t>(K::kSetParams) == T::SET_PARAMS &&
              static_cast<int8_t>(K::kClearTargets) == T::CLEAR_TARGETS &&
              static_cast<int8_t>(K::kFit) == T::FIT && static_cast<int8_t>(K::kReset) == T::RESET,
              "CommandKind must mirror teach_command_t's constants");
static_assert(static_cast<int8_t>(controller::DemonstrationKind::kBatch) ==
                      kitt::demonstration_t::KIND_BATCH &&
                  static_cast<int8_t>(controller::DemonstrationKind::kRefinement) ==
                      kitt::demonstration_t::KIND_REFINEMENT,
              "DemonstrationKind must mirror demonstration_t's constants");

}  // namespace

bool decodeTeachCommand(const kitt::teach_command_t& msg, controller::TeachCommand& out) {
  const size_t count = static_cast<size_t>(std::max(0, msg.num_params));
  if (msg.param_names.size() < count || msg.param_values.size() < count) return false;
  out.kind = static_cast<controller::CommandKind>(msg.command);
  out.sequence = msg.sequence;
  out.primitive = msg.primitive;
  out.params.clear();
  out.params.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    out.params.emplace_back(msg.param_names[i], msg.param_values[i]);
  }
  return true;
}

bool decodePrimitive(const kitt::primitive_t& msg, const core::KinematicModel& model,
                     controller::PrimitiveTrajectory& out) {
  if (msg.dim != 3 || msg.num_samples < 2 || !(msg.sample_period > 0.0) ||
      !std::isfinite(msg.sample_period) ||
      msg.position.size() != static_cast<size_t>(msg.num_samples) ||
      msg.velocity.size() != static_cast<size_t>(msg.num_samples)) {
    return false;
  }
  controller::PrimitiveTrajectory p;
  p.name = msg.name;
  p.version = msg.version;
  p.sample_period = msg.sample_period;
  p.point_in_link = core::Vector3(msg.point_in_link[0], msg.point_in_link[1], msg.point_in_link[2]);
  if (!p.point_in_link.allFinite()) return false;
  if (msg.name == "ee") {
    const core::LinkFrame& tip = model.link(model.tipLink());
    p.body = tip.body;
    p.p_BP = tip.X_BL.translation();
  } else {
    const int link = model.findLink(msg.name);
    if (link < 0 || model.link(link).body <= 0) return false;
    p.body = model.link(link).body;
    p.p_BP = model.link(link).X_BL * p.point_in_link;
  }
  p.position.reserve(static_cast<size_t>(msg.num_samples));
  p.velocity.reserve(static_cast<size_t>(msg.num_samples));
  for (int i = 0; i < msg.num_samples; ++i) {
    const auto& x = msg.position[static_cast<size_t>(i)];
    const auto& v = msg.velocity[static_cast<size_t>(i)];
    if (x.size() != 3 || v.size() != 3 || !allFinite(x) || !allFinite(v)) return false;
    p.position.emplace_back(x[0], x[1], x[2]);
    p.velocity.emplace_back(v[0], v[1], v[2]);
  }
  out = std::move(p);
  return true;
}

void encodeDemonstration(const controller::DemonstrationView& demo, kitt::demonstration_t& d) {
  const size_t count = demo.count;
  d.utime = demo.utime;
  // id "<primitive>-<utime>" without a temporary string.
  char utime[24];
  const auto written = std::to_chars(utime, utime + sizeof(utime), demo.utime);
  d.id.assign(demo.primitive.data(), demo.primitive.size());
  d.id += '-';
  d.id.append(utime, written.ptr);
  d.primitive.assign(demo.primitive.data(), demo.primitive.size());
  d.kind = static_cast<int8_t>(demo.kind);
  d.base_version = demo.base_version;
  d.source = "kitt-controller";
  for (int i = 0; i < 3; ++i) d.point_in_link[i] = demo.point_in_link(i);
  d.correction_start = demo.correction_start;
  d.sample_period = demo.sample_period;
  d.num_samples = static_cast<int32_t>(count);
  d.num_dims = 3;
  d.dim_names.resize(3);
  d.dim_names[0] = "x";
  d.dim_names[1] = "y";
  d.dim_names[2] = "z";
  // The arrays only grow: a message reused with room for the samples is filled in place.
  if (d.t.size() < count) d.t.resize(count);
  if (d.position.size() < count) d.position.resize(count);
  for (size_t k = 0; k < count; ++k) {
    const core::Vector3& p = demo.position[k];
    d.t[k] = static_cast<double>(k) * demo.sample_period;
    std::vector<double>& row = d.position[k];
    row.resize(3);
    row[0] = p(0);
    row[1] = p(1);
    row[2] = p(2);
  }
}

void reserveDemonstration(const core::KinematicModel& model, size_t samples,
                          kitt::demonstration_t& d) {
  size_t longest = 2;  // "ee"
  for (int b = 0; b < model.numBodies(); ++b) longest = std::max(longest, model.bodyName(b).size());
  // The largest demonstration: the longest name, the longest id, every sample.
  d.primitive.assign(longest, 'x');
  d.id.assign(longest + 1 + std::numeric_limits<int64_t>::digits10 + 2, 'x');
  d.source = "kitt-controller";
  d.num_samples = static_cast<int32_t>(samples);
  d.num_dims = 3;
  d.dim_names = {"x", "y", "z"};
  d.t.assign(samples, 0.0);
  d.position.assign(samples, std::vector<double>(3, 0.0));
}

}  // namespace kitt::codec

namespace kitt::controller {

CommandResult applyCommand(Controller& controller, const kitt::teach_command_t& msg,
                           std::string* reason) {
  TeachCommand command;
  if (!codec::decodeTeachCommand(msg, command)) {
    controller.rejectCommand();
    if (reason != nullptr) {
      *reason = "malformed command: num_params " + std::to_string(msg.num_params) + " with " +
                std::to_string(msg.param_names.size()) + " names and " +
                std::to_string(msg.param_values.size()) + " values";
    }
    return msg.command == kitt::teach_command_t::SET_PARAMS ? CommandResult::kBadParam
                                                            : CommandResult::kRejected;
  }
  return controller.applyCommand(command, reason);
}

bool setPrimitive(Controller& controller, const kitt::primitive_t& msg) {
  PrimitiveTrajectory primitive;
  if (!codec::decodePrimitive(msg, controller.model(), primitive)) {
    controller.rejectPrimitive();
    return false;
  }
  return controller.setPrimitive(std::move(primitive));
}

void takeDemonstrations(Controller& controller, std::vector<kitt::demonstration_t>& out) {
  std::vector<controller::DemonstrationView> views(
      static_cast<size_t>(controller.maxDemonstrations()));
  const int count = controller.pendingDemonstrations(views.data(), static_cast<int>(views.size()));
  for (int i = 0; i < count; ++i) {
    kitt::demonstration_t msg;
    codec::encodeDemonstration(views[static_cast<size_t>(i)], msg);
    out.push_back(std::move(msg));
  }
  controller.clearDemonstrations();
}

}  // namespace kitt::controller
