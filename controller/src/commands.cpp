// The command intake of the state machine: TEACH_COMMAND, primitives, demonstrations. Not RT:
// these run on the controller's thread between steps and may allocate.

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "kitt/controller/controller.hpp"
#include "transitions.hpp"

namespace kitt::controller {

namespace {

// Why a busy controller refuses a command: the mode (or the recording) that forbids it.
std::string forbiddenBy(const ControllerState& s, CommandKind kind) {
  std::string what = s.recording ? "recording '" + s.rec_primitive + "'"
                                 : std::string("mode ") + modeName(s.mode);
  return what + " forbids " + commandName(kind) + " (STOP first)";
}

}  // namespace

const char* modeName(Mode mode) {
  switch (mode) {
    case Mode::kIdle: return "IDLE";
    case Mode::kTeach: return "TEACH";
    case Mode::kWaitGrasp: return "WAIT_GRASP";
    case Mode::kWaitRelease: return "WAIT_RELEASE";
    case Mode::kExecute: return "EXECUTE";
    case Mode::kHome: return "HOME";
    case Mode::kImpedance: return "IMPEDANCE";
    case Mode::kFault: return "FAULT";
    case Mode::kHeld: return "HELD";
  }
  return "unknown";
}

const char* commandName(CommandKind kind) {
  switch (kind) {
    case CommandKind::kTeach: return "TEACH";
    case CommandKind::kRecordStart: return "RECORD_START";
    case CommandKind::kRecordStop: return "RECORD_STOP";
    case CommandKind::kExecute: return "EXECUTE";
    case CommandKind::kStop: return "STOP";
    case CommandKind::kHome: return "HOME";
    case CommandKind::kSetParams: return "SET_PARAMS";
    case CommandKind::kClearTargets: return "CLEAR_TARGETS";
    case CommandKind::kFit: return "FIT";
    case CommandKind::kReset: return "RESET";
  }
  return "unknown";
}

std::vector<std::string> ownParams(const ControllerParams& params, const TeachCommand& command) {
  std::vector<std::string> own;
  ControllerParams probe = params;
  for (const auto& [name, value] : command.params) {
    // A name is the controller's when setParam knows it (whatever the value).
    if (setParam(probe, name, 1.0) != SetParamResult::kUnknownName) own.push_back(name);
  }
  return own;
}

CommandResult applyCommand(ControllerParams& params, ControllerState& s,
                           const TeachCommand& command, std::string* reason) {
  const core::KinematicModel& model = *s.model;
  auto say = [&](const std::string& text) {
    if (reason != nullptr) *reason = text;
  };
  auto reject = [&](const std::string& why) {
    say(why);
    ++s.counters.rejected_commands;
    return CommandResult::kRejected;
  };
  auto taken = [&](CommandResult r) {
    s.last_sequence = command.sequence;
    return r;
  };
  const bool busy = s.mode == Mode::kExecute || s.mode == Mode::kImpedance ||
                    s.mode == Mode::kWaitGrasp || s.mode == Mode::kWaitRelease ||
                    s.mode == Mode::kHome || s.recording;
  const char* const kNoStatus = "no valid LWR_STATUS received yet";
  say("");
  // A driver that holds away from the command would hold a new motion too.
  const bool held = s.mode == Mode::kHeld && s.setpoint_away;
  const std::string held_reason =
      "mode HELD: the driver holds the arm (its set-point " +
      std::to_string(s.setpoint_distance) + " rad from the command); wait until it follows";
  switch (command.kind) {
    case CommandKind::kTeach: {
      if (!s.initialized) return reject(kNoStatus);
      if (busy) return reject(forbiddenBy(s, command.kind));
      if (held) return reject(held_reason);
      detail::holdOrientation(s);
      s.mode = Mode::kTeach;
      s.phase = Phase::kNone;
      s.tasks.xdot_ic.setZero();
      detail::beginTare(params, s);
      return taken(CommandResult::kOk);
    }
    case CommandKind::kRecordStart: {
      if (s.recording) return reject("already recording '" + s.rec_primitive + "'");
      if (s.mode != Mode::kTeach) {
        return reject(std::string("mode ") + modeName(s.mode) +
                      " forbids RECORD_START (TEACH first)");
      }
      const std::string name = command.primitive.empty() ? "ee" : command.primitive;
      if (name != "ee") {
        const int body = model.findBody(name);
        if (body <= 0 || model.bodyName(body) != name) {
          return reject("unknown primitive '" + name + "' (\"ee\" or a moving link of the chain)");
        }
      }
      s.rec_primitive = name;
      s.recording = true;
      s.rec_count = 0;
      s.rec_next = 0.0;
      s.rec_time = 0.0;
      return taken(CommandResult::kOk);
    }
    case CommandKind::kRecordStop: {
      if (!s.recording) return reject("not recording (RECORD_START first)");
      s.recording = false;
      if (s.rec_count < 2) {
        return reject("recording of '" + s.rec_primitive + "' too short (" +
                      std::to_string(s.rec_count) + " samples, at least 2), discarded");
      }
      s.pending = PendingKind::kBatch;
      s.pending_utime = s.last_utime;
      return taken(CommandResult::kOk);
    }
    case CommandKind::kExecute: {
      if (!s.initialized) return reject(kNoStatus);
      if (busy) return reject(forbiddenBy(s, command.kind));
      if (held) return reject(held_reason);
      if (!command.primitive.empty() && command.primitive != "ee") {
        return reject("unknown primitive '" + command.primitive +
                      "' (EXECUTE runs \"ee\" with the newest null-space primitive)");
      }
      bool impedance = false;
      for (const auto& [name, value] : command.params) {
        if (name != "impedance") {
          return reject("unknown EXECUTE option '" + name + "' (only impedance)");
        }
        impedance = value != 0.0;
      }
      const PrimitiveTrajectory* ee = nullptr;
      const PrimitiveTrajectory* ns = nullptr;
      for (const PrimitiveTrajectory& p : s.library) {
        if (p.name == "ee") {
          ee = &p;
        } else {
          ns = &p;  // the library keeps receipt order: the last is the newest null-space one
        }
      }
      if (ee == nullptr) return reject("no version of primitive 'ee' received yet (FIT first)");
      // The newest versions are taken now and kept for the whole execution.
      s.exec_ee = *ee;
      s.exec_has_ns = ns != nullptr && !impedance;
      if (s.exec_has_ns) s.exec_ns = *ns;
      s.exec_impedance = impedance;
      if (params.touch_targets && !s.grasp_set && !impedance) {
        detail::holdOrientation(s);
        s.mode = Mode::kWaitGrasp;
        s.touching = false;
        s.untouched_time = 0.0;
      } else {
        detail::enterExecuteStart(params, s);
      }
      // The impedance comparison detects no contact: no tare for it.
      if (!impedance) detail::beginTare(params, s);
      say("executing ee v" + std::to_string(ee->version));
      return taken(CommandResult::kOk);
    }
    case CommandKind::kStop: {
      s.recording = false;
      if (s.mode == Mode::kImpedance && s.initialized) s.q_cmd = s.q_msr;
      s.tasks.qdot_prev.setZero(s.n);
      detail::enterIdle(s);
      return taken(CommandResult::kOk);
    }
    case CommandKind::kHome: {
      if (!s.initialized) return reject(kNoStatus);
      if (busy) return reject(forbiddenBy(s, command.kind));
      if (held) return reject(held_reason);
      s.home_from = s.q_cmd;
      const double distance = (params.home - s.q_cmd).cwiseAbs().maxCoeff();
      s.home_T = std::max(params.home_min_time, 1.875 * distance / params.home_speed);
      s.t_home = 0.0;
      s.mode = Mode::kHome;
      s.phase = Phase::kNone;
      return taken(CommandResult::kOk);
    }
    case CommandKind::kSetParams: {
      ControllerParams next = params;
      std::string set;
      for (const auto& [name, value] : command.params) {
        const SetParamResult r = setParam(next, name, value);
        if (r == SetParamResult::kUnknownName) continue;  // another receiver's, or no one's
        if (r == SetParamResult::kInvalidValue) {
          say(describeParam(name, value, setParamLimit(name)));
          ++s.counters.rejected_commands;
          return CommandResult::kBadParam;
        }
        set += (set.empty() ? "" : ", ") + name + " = " + std::to_string(value);
      }
      if (set.empty()) {
        say("no controller parameter named");
        return CommandResult::kIgnored;
      }
      const std::string problem = liveProblem(next, s.n);
      if (!problem.empty()) {
        say(problem);
        ++s.counters.rejected_commands;
        return CommandResult::kBadParam;
      }
      params = next;
      s.tasks.ttc.setPole(params.ttc.pole);
      for (StackSolver& solver : s.tasks.solver) solver.setEps(params.ik_eps);
      s.tasks.vel_limit = model.velocityLimits() * params.velocity_scale;
      say(set);
      return taken(CommandResult::kOk);
    }
    case CommandKind::kClearTargets:
      s.grasp_set = false;
      s.release_set = false;
      s.release_follows = false;
      return taken(CommandResult::kOk);
    case CommandKind::kFit:
    case CommandKind::kReset:
      return taken(CommandResult::kIgnored);
  }
  return reject("unknown command " + std::to_string(static_cast<int>(command.kind)));
}

bool installPrimitive(const ControllerParams& params, ControllerState& s,
                      PrimitiveTrajectory primitive) {
  // The recording buffer holds max_record_time: a longer primitive could not be recorded back.
  if (primitive.empty() ||
      static_cast<double>(primitive.position.size() - 1) * primitive.sample_period >
          params.max_record_time) {
    ++s.counters.rejected_primitives;
    return false;
  }
  for (auto it = s.library.begin(); it != s.library.end(); ++it) {
    if (it->name == primitive.name) {
      s.library.erase(it);
      break;
    }
  }
  s.library.push_back(std::move(primitive));
  return true;
}

int maxDemonstrations(const ControllerState& s) { return s.model->numBodies(); }

int pendingDemonstrations(const ControllerParams& params, const ControllerState& s,
                          DemonstrationView* out, int max) {
  if (s.pending == PendingKind::kNone) return 0;
  const core::KinematicModel& model = *s.model;
  const size_t capacity = s.rec_q.size();
  int count = 0;
  // Point i of ControllerState::rec_points.
  auto make = [&](std::string_view primitive, DemonstrationKind kind, int version, size_t point,
                  const core::Vector3& point_in_link, double correction_start) {
    if (count >= max) return;
    DemonstrationView& d = out[count++];
    d.utime = s.pending_utime;
    d.primitive = primitive;
    d.kind = kind;
    d.base_version = version;
    d.point_in_link = point_in_link;
    d.correction_start = correction_start;
    d.sample_period = params.record_period;
    d.position = s.rec_points.data() + point * capacity;
    d.count = s.rec_count;
  };
  const size_t ns_point = static_cast<size_t>(model.numBodies());
  if (s.pending == PendingKind::kBatch) {
    if (s.rec_primitive == "ee") {
      make("ee", DemonstrationKind::kBatch, 0, 0, core::Vector3::Zero(), -1.0);
    } else {
      const int body = model.findBody(s.rec_primitive);
      make(s.rec_primitive, DemonstrationKind::kBatch, 0, static_cast<size_t>(body),
           model.bodyEndPoint(body), -1.0);
    }
    return count;
  }
  double first_ee = -1.0;
  for (int b = 1; b < model.numBodies(); ++b) {
    const double first = s.first_touch[static_cast<size_t>(b)];
    if (corrected(params, s, b) && isEndEffectorBody(s, b) &&
        (first_ee < 0.0 || first < first_ee)) {
      first_ee = first;
    }
  }
  if (first_ee >= 0.0) {
    // A correction touching the end effector refines "ee": the executed flange trajectory of
    // the whole execution, correction_start = the first interaction.
    make("ee", DemonstrationKind::kRefinement, s.exec_ee.version, 0, core::Vector3::Zero(),
         first_ee);
  }
  for (int b = 1; b < model.numBodies(); ++b) {
    const double first = s.first_touch[static_cast<size_t>(b)];
    if (!corrected(params, s, b) || isEndEffectorBody(s, b)) continue;
    // A correction on another link teaches (base_version 0) or refines that link's
    // null-space primitive: the trajectory of its contact point (end of the link), or of the
    // refined primitive's own point.
    const bool refines = s.exec_has_ns && s.exec_ns.body == b;
    make(model.bodyName(b), DemonstrationKind::kRefinement, refines ? s.exec_ns.version : 0,
         refines ? ns_point : static_cast<size_t>(b),
         refines ? s.exec_ns.point_in_link : model.bodyEndPoint(b), first);
  }
  return count;
}

void clearDemonstrations(ControllerState& s) { s.pending = PendingKind::kNone; }

void takeDemonstrations(const ControllerParams& params, ControllerState& s,
                        std::vector<Demonstration>& out) {
  std::vector<DemonstrationView> views(static_cast<size_t>(maxDemonstrations(s)));
  const int count =
      pendingDemonstrations(params, s, views.data(), static_cast<int>(views.size()));
  for (int i = 0; i < count; ++i) {
    const DemonstrationView& v = views[static_cast<size_t>(i)];
    Demonstration d;
    d.utime = v.utime;
    d.primitive = std::string(v.primitive);
    d.kind = v.kind;
    d.base_version = v.base_version;
    d.point_in_link = v.point_in_link;
    d.correction_start = v.correction_start;
    d.sample_period = v.sample_period;
    d.position.assign(v.position, v.position + v.count);
    out.push_back(std::move(d));
  }
  clearDemonstrations(s);
}

}  // namespace kitt::controller
