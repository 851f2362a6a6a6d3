#include "kitt/fri/driver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include "kitt/core/check.hpp"
#include "kitt/fri/conversions.hpp"

namespace kitt::fri {

namespace {

// A KRC timestamp that goes back by more than this is a restarted KRC, not reordering.
constexpr double kRestartTimeJump = 1.0;  // s

[[noreturn]] void configError(const std::string& field, double value, const std::string& range) {
  std::ostringstream os;
  os << "kitt-fri: " << field << " = " << value << " is invalid: expected " << range;
  throw core::ConfigError(os.str());
}

double mirrorOf(const MsrData& msr, int j) {
  // The KRC's total set-point (friRemote): interpolator position plus FRI's offset.
  return static_cast<double>(msr.data.cmd_jnt_pos[j]) +
         static_cast<double>(msr.data.cmd_jnt_pos_fri_offset[j]);
}

void pushEcho(DriverState& s, int64_t utime, double robot_time) {
  s.echo_utime[static_cast<size_t>(s.echo_head)] = utime;
  s.echo_time[static_cast<size_t>(s.echo_head)] = robot_time;
  s.echo_head = (s.echo_head + 1) % kEchoHistory;
  s.echo_count = std::min(s.echo_count + 1, kEchoHistory);
}

// Robot time of the published status with this utime, or NaN when none of the recent ones.
double echoedTime(const DriverState& s, int64_t utime) {
  for (int i = 0; i < s.echo_count; ++i) {
    const int k = (s.echo_head - 1 - i + kEchoHistory) % kEchoHistory;
    if (s.echo_utime[static_cast<size_t>(k)] == utime) return s.echo_time[static_cast<size_t>(k)];
  }
  return std::numeric_limits<double>::quiet_NaN();
}

void startSession(const DriverParams& p, DriverState& s, const MsrData& msr, int64_t host_us) {
  if (s.session_active) ++s.counters.resyncs;
  s.session_active = true;
  s.msr_period = msr.intf.desired_msr_sample_time;
  s.cmd_period = msr.intf.desired_cmd_sample_time;
  s.implausible_run = 0;
  s.trip_run = 0;
  s.robot_time = static_cast<double>(msr.intf.timestamp);
  s.session_start_time = s.robot_time;
  s.clock_offset = static_cast<double>(host_us) * 1e-6 - s.robot_time;
  s.echo_count = 0;
  s.echo_head = 0;
  s.q_prev = jointsFromKuka(msr.data.msr_jnt_pos);
  s.qd.setZero(kNumJoints);
  s.command_valid = false;
  s.commanding = false;
  s.following = false;
  s.tripped = false;
  s.below_release = false;
  s.quality_ok = false;
  for (int j = 0; j < kNumJoints; ++j) s.last_sent(j) = mirrorOf(msr, j);
  s.last_sent_torque.setZero(kNumJoints);
  // Whatever the KRC ran before (a driver restarted in command mode), the session starts at
  // the hold impedance; the rate limits apply from there.
  s.last_sent_stiffness.setConstant(kNumJoints, p.impedance.hold_stiffness);
  s.last_sent_damping.setConstant(kNumJoints, p.impedance.hold_damping);
  s.impedance_valid = false;
  s.hold_latched = false;
}

double floatUlp(float x);

// Robot time for a datagram `d` cycles after the previous one: the previous time plus the
// counted cycles, kept within one float ulp of the KRC's float32 timestamp.
double reconstructTime(const DriverState& s, const MsrData& msr, int d) {
  const double ts = static_cast<double>(msr.intf.timestamp);
  const double ulp = floatUlp(msr.intf.timestamp);
  const double predicted =
      s.robot_time + d * static_cast<double>(msr.intf.desired_msr_sample_time);
  return std::clamp(predicted, ts - ulp, ts + ulp);
}

bool drivesOk(const MsrData& msr) {
  return (msr.robot.power & kAllDrives) == kAllDrives && msr.robot.error == 0;
}

double floatUlp(float x) {
  const float a = std::fabs(x);
  return static_cast<double>(std::nextafter(a, INFINITY)) - static_cast<double>(a);
}

// Consistency of a decodable datagram `d` sequence steps after the previous one (see the file
// comment of driver.hpp).
bool plausible(const DriverParams& p, const MsrData& msr, const DriverState& s, int d) {
  if (msr.intf.desired_msr_sample_time != s.msr_period ||
      msr.intf.desired_cmd_sample_time != s.cmd_period) {
    return false;
  }
  const double period = static_cast<double>(s.msr_period);
  const double ts = static_cast<double>(msr.intf.timestamp);
  const double ulp = floatUlp(msr.intf.timestamp);
  if (std::fabs(ts - (s.robot_time + d * period)) > 0.1 + ulp) return false;
  if (ulp < 0.25 * period) {
    const double counted = (ts - static_cast<double>(s.last_timestamp)) / period;
    if (std::fabs(counted - d) > 0.5) return false;
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const double jump = std::fabs(static_cast<double>(msr.data.msr_jnt_pos[j]) - s.q_prev(j));
    if (jump > 2.0 * p.velocity_limit(j) * d * period + 0.01) return false;
  }
  if (s.commanding && toState(msr.intf.state) == State::kCmd && drivesOk(msr)) {
    const double cycle = static_cast<double>(s.cmd_period);
    for (int j = 0; j < kNumJoints; ++j) {
      if (std::fabs(mirrorOf(msr, j) - s.last_sent(j)) > 2.0 * maxStep(p, j, cycle) + 1e-5) {
        return false;
      }
    }
  }
  return true;
}

// The KRL program runs the wanted strategy: it reports it in $FRI_TO_INT[15] and the KRC's
// robot.control is the matching FRI_CTRL value.
bool strategyReady(const MsrData& msr, int32_t wanted) {
  const int32_t krl = msr.krl.int_data[kKrlStrategySlot - 1];
  const Control control = toControl(msr.robot.control);
  if (krl != wanted) return false;
  if (wanted == kKrlStrategyPosition) return control == Control::kPosition;
  if (wanted == kKrlStrategyJointImpedance) return control == Control::kJointImpedance;
  return false;
}

int32_t handshakeRequest(const DriverParams& p, State fri_state, Quality quality,
                         bool strategy_ready, DriverState& s) {
  if (s.shutdown_requested) return kRequestStop;
  if (!p.auto_command) return kRequestNone;
  if (s.start_blocked) return fri_state == State::kCmd ? kRequestStop : kRequestNone;
  // Another strategy is wanted: back to monitor mode, where the KRL program may switch.
  if (fri_state == State::kCmd) return strategy_ready ? kRequestStart : kRequestStop;
  if (fri_state != State::kMon) {
    s.quality_ok = false;
    return kRequestNone;
  }
  if (static_cast<int>(quality) >= static_cast<int>(p.min_start_quality)) {
    if (!s.quality_ok) {
      s.quality_ok = true;
      s.quality_ok_since = s.robot_time;
    }
  } else {
    s.quality_ok = false;
  }
  const bool settled = s.quality_ok && s.robot_time - s.quality_ok_since >= p.quality_settle;
  return settled && strategy_ready ? kRequestStart : kRequestNone;
}

void updateTrip(const DriverParams& p, const MsrData& msr, DriverState& s) {
  bool above = false;
  bool below_half = true;
  for (int j = 0; j < kNumJoints; ++j) {
    const double tau = std::fabs(static_cast<double>(msr.data.est_ext_jnt_trq[j]));
    if (tau > p.ext_torque_limit(j)) above = true;
    if (tau >= 0.5 * p.ext_torque_limit(j)) below_half = false;
  }
  s.trip_run = above ? s.trip_run + 1 : 0;
  if (s.trip_run >= kTripCycles) {
    if (!s.tripped) ++s.counters.ext_torque_trips;
    s.tripped = true;
    s.below_release = false;
    return;
  }
  if (above) return;
  if (!s.tripped) return;
  if (!below_half || p.trip_release <= 0.0) {
    s.below_release = false;
    return;
  }
  if (!s.below_release) {
    s.below_release = true;
    s.below_since = s.robot_time;
  }
  if (s.robot_time - s.below_since >= p.trip_release) {
    s.tripped = false;
    s.below_release = false;
  }
}

// Move @p value towards @p wanted by at most @p step; sets @p limited when it had to.
double rateLimited(double value, double wanted, double step, bool& limited) {
  const double v = std::clamp(wanted, value - step, value + step);
  if (v != wanted) limited = true;
  return v;
}

// The impedance of a strategy-30 answer (see driver.hpp's file comment); writes
// last_sent_stiffness/damping/torque. `use_command`: following with a fresh impedance command.
void impedanceAnswer(const DriverParams& p, const MsrData& msr, bool commanding,
                     bool use_command, double cycle, DriverState& s) {
  const ImpedanceParams& ip = p.impedance;
  Counters& c = s.counters;
  if (!commanding) {
    // Outside command mode the KRC does not use them; friStart then begins at the hold values.
    s.last_sent_stiffness.setConstant(ip.hold_stiffness);
    s.last_sent_damping.setConstant(ip.hold_damping);
    s.last_sent_torque.setZero();
    return;
  }
  bool clamped = false;
  bool limited = false;
  for (int j = 0; j < kNumJoints; ++j) {
    double k = ip.hold_stiffness;
    double d = ip.hold_damping;
    double tau = 0.0;
    if (use_command) {
      const ImpedanceCommand& cmd = s.impedance;
      k = std::clamp(cmd.stiffness(j), 0.0, ip.max_stiffness);
      d = std::clamp(cmd.damping(j), 0.0, 1.0);
      tau = std::clamp(cmd.torque(j), -ip.max_torque(j), ip.max_torque(j));
      if (k != cmd.stiffness(j) || d != cmd.damping(j) || tau != cmd.torque(j)) clamped = true;
      // Near a joint limit the joint is held stiff towards the inside (the set-point is clamped
      // inside the shrunk limits): no zero-stiffness joint is pushed into its end stop.
      const double q = static_cast<double>(msr.data.msr_jnt_pos[j]);
      if ((q < p.lower(j) + p.limit_margin || q > p.upper(j) - p.limit_margin) &&
          k < ip.hold_stiffness) {
        k = ip.hold_stiffness;
        d = std::max(d, ip.hold_damping);
        clamped = true;
      }
    }
    s.last_sent_stiffness(j) = rateLimited(s.last_sent_stiffness(j), k,
                                           ip.max_stiffness_rate * cycle, limited);
    s.last_sent_damping(j) = rateLimited(s.last_sent_damping(j), d, ip.max_damping_rate * cycle,
                                         limited);
    s.last_sent_torque(j) = rateLimited(s.last_sent_torque(j), tau, ip.max_torque_rate * cycle,
                                        limited);
  }
  if (use_command && clamped && s.impedance_id_clamped != s.impedance_id) {
    s.impedance_id_clamped = s.impedance_id;
    ++c.impedance_clamped;
  }
  if (use_command && limited && s.impedance_id_rate != s.impedance_id) {
    s.impedance_id_rate = s.impedance_id;
    ++c.impedance_rate_limited;
  }
}

}  // namespace

const char* toString(HoldReason reason) {
  switch (reason) {
    case HoldReason::kNone: return "following";
    case HoldReason::kNotCommandMode: return "not_command_mode";
    case HoldReason::kDrivesOff: return "drives_off";
    case HoldReason::kNoCommand: return "no_fresh_command";
    case HoldReason::kNotEngaged: return "not_engaged";
    case HoldReason::kExtTorqueTrip: return "ext_torque_trip";
  }
  return "unknown";
}

DriverState::DriverState() {
  q_prev.setZero(kNumJoints);
  qd.setZero(kNumJoints);
  command.resize(kNumJoints);
  last_sent.setZero(kNumJoints);
  last_sent_torque.setZero(kNumJoints);
  last_sent_stiffness.setZero(kNumJoints);
  last_sent_damping.setZero(kNumJoints);
  hold_position.setZero(kNumJoints);
}

ImpedanceCommand::ImpedanceCommand() {
  stiffness.setZero(kNumJoints);
  damping.setZero(kNumJoints);
  torque.setZero(kNumJoints);
}

DriverOutput::DriverOutput() { status.resize(kNumJoints); }

DriverParams DriverParams::fromModel(const core::KinematicModel& model,
                                     double ext_torque_fraction, double torque_fraction) {
  if (model.numJoints() != kNumJoints) {
    configError("URDF joint count (" + model.source() + ")", model.numJoints(), "7 (LWR 4+)");
  }
  if (!(ext_torque_fraction > 0.0 && ext_torque_fraction <= 1.0)) {
    configError("ext_torque_fraction", ext_torque_fraction, "(0, 1] of the effort limits");
  }
  if (!(torque_fraction >= 0.0 && torque_fraction <= 1.0)) {
    configError("torque_fraction", torque_fraction, "[0, 1] of the effort limits");
  }
  DriverParams p;
  p.impedance.max_torque = torque_fraction * model.effortLimits();
  p.lower = model.lowerLimits();
  p.upper = model.upperLimits();
  p.velocity_limit = model.velocityLimits();
  p.ext_torque_limit = ext_torque_fraction * model.effortLimits();
  return p;
}

void DriverParams::validate() const {
  if (lower.size() != kNumJoints || upper.size() != kNumJoints ||
      velocity_limit.size() != kNumJoints || ext_torque_limit.size() != kNumJoints) {
    configError("limit vector size", static_cast<double>(lower.size()), "7 entries each");
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const std::string idx = "[" + std::to_string(j) + "]";
    if (!std::isfinite(lower(j)) || !std::isfinite(upper(j)) ||
        upper(j) - lower(j) <= 2.0 * limit_margin) {
      configError("joint limits" + idx + " upper - lower", upper(j) - lower(j),
                  "finite and wider than 2 * limit_margin");
    }
    if (!(velocity_limit(j) > 0.0) || !std::isfinite(velocity_limit(j))) {
      configError("velocity_limit" + idx, velocity_limit(j), "> 0");
    }
    if (!(ext_torque_limit(j) > 0.0)) configError("ext_torque_limit" + idx, ext_torque_limit(j), "> 0");
  }
  if (!(limit_margin >= 0.0 && limit_margin < 0.5)) configError("limit_margin", limit_margin, "[0, 0.5) rad");
  if (!(velocity_scale > 0.0 && velocity_scale <= 1.0)) configError("velocity_scale", velocity_scale, "(0, 1]");
  if (!(start_guard >= 0.0 && start_guard <= 60.0)) configError("start_guard", start_guard, "[0, 60] s");
  if (!(command_timeout > 0.0 && command_timeout <= 1.0)) configError("command_timeout", command_timeout, "(0, 1] s");
  if (!(engage_tolerance > 0.0 && engage_tolerance <= 1.0)) configError("engage_tolerance", engage_tolerance, "(0, 1] rad");
  if (!(trip_release >= 0.0 && trip_release <= 600.0)) configError("trip_release", trip_release, "[0, 600] s");
  if (ext_torque_sign != 1.0 && ext_torque_sign != -1.0) configError("ext_torque_sign", ext_torque_sign, "+1 or -1");
  if (static_cast<int>(min_start_quality) < static_cast<int>(Quality::kBad)) {
    configError("min_start_quality", static_cast<int>(min_start_quality), "BAD (1), OK (2) or PERFECT (3)");
  }
  if (!(quality_settle >= 0.0 && quality_settle <= 60.0)) configError("quality_settle", quality_settle, "[0, 60] s");
  if (!(velocity_cutoff > 0.0)) configError("velocity_cutoff", velocity_cutoff, "> 0 Hz");
  if (!(clock_filter >= 0.0 && clock_filter < 1.0)) configError("clock_filter", clock_filter, "[0, 1)");
  if (!(link_timeout > 0.0 && link_timeout <= 10.0)) configError("link_timeout", link_timeout, "(0, 10] s");
  if (strategy != kKrlStrategyPosition && strategy != kKrlStrategyJointImpedance) {
    configError("strategy", strategy, "10 (joint position) or 30 (joint impedance)");
  }
  const ImpedanceParams& ip = impedance;
  if (!(ip.max_stiffness > 0.0 && ip.max_stiffness <= 5000.0)) {
    configError("impedance.max_stiffness", ip.max_stiffness, "(0, 5000] Nm/rad");
  }
  if (!(ip.hold_stiffness >= kMinHoldStiffness && ip.hold_stiffness <= ip.max_stiffness)) {
    configError("impedance.hold_stiffness", ip.hold_stiffness,
                "[100, max_stiffness] Nm/rad (the hold is never limp)");
  }
  if (!(ip.hold_damping >= 0.0 && ip.hold_damping <= 1.0)) {
    configError("impedance.hold_damping", ip.hold_damping, "[0, 1]");
  }
  if (!(ip.max_stiffness_rate > 0.0 && std::isfinite(ip.max_stiffness_rate))) {
    configError("impedance.max_stiffness_rate", ip.max_stiffness_rate, "> 0 Nm/rad per s");
  }
  if (!(ip.max_damping_rate > 0.0 && std::isfinite(ip.max_damping_rate))) {
    configError("impedance.max_damping_rate", ip.max_damping_rate, "> 0 per s");
  }
  if (!(ip.max_torque_rate > 0.0 && std::isfinite(ip.max_torque_rate))) {
    configError("impedance.max_torque_rate", ip.max_torque_rate, "> 0 Nm/s");
  }
  if (ip.max_torque.size() != kNumJoints) {
    configError("impedance.max_torque size", static_cast<double>(ip.max_torque.size()), "7 entries");
  }
  for (int j = 0; j < kNumJoints; ++j) {
    if (!(ip.max_torque(j) >= 0.0 && std::isfinite(ip.max_torque(j)))) {
      configError("impedance.max_torque[" + std::to_string(j) + "]", ip.max_torque(j), ">= 0 Nm");
    }
  }
}

double maxStep(const DriverParams& params, int j, double cycle) {
  return params.velocity_scale * params.velocity_limit(j) * cycle;
}

void requestShutdown(DriverState& state) { state.shutdown_requested = true; }

Admission admitImpedance(const DriverParams& params, bool decode_ok,
                         const ImpedanceCommand& command, DriverState& state) {
  Counters& c = state.counters;
  ++c.impedance_received;
  bool valid = decode_ok && (command.strategy == kKrlStrategyPosition ||
                             command.strategy == kKrlStrategyJointImpedance);
  if (valid) {
    valid = command.stiffness.size() == kNumJoints && command.damping.size() == kNumJoints &&
            command.torque.size() == kNumJoints && command.stiffness.allFinite() &&
            command.damping.allFinite() && command.torque.allFinite();
  }
  if (!valid) {
    ++c.impedance_rejected;
    return Admission::kRejected;
  }
  if (!state.session_active ||
      state.robot_time - state.session_start_time < params.start_guard) {
    ++c.impedance_guarded;
    return Admission::kGuarded;
  }
  const double t = echoedTime(state, command.utime);
  if (std::isnan(t)) {
    ++c.impedance_stale;
    return Admission::kStale;
  }
  state.impedance = command;
  state.impedance_valid = true;
  state.impedance_time = t;
  ++state.impedance_id;
  ++c.impedance_accepted;
  if (state.desired_strategy != command.strategy) {
    if (state.desired_strategy != 0) ++c.strategy_changes;
    state.desired_strategy = command.strategy;
  }
  return Admission::kAccepted;
}

Admission admitCommand(const DriverParams& params, core::DecodeStatus decode,
                       const core::JointCommand& command, DriverState& state) {
  ++state.counters.commands_received;
  if (decode != core::DecodeStatus::kOk || !command.has_position) {
    ++state.counters.commands_rejected;
    return Admission::kRejected;
  }
  if (!state.session_active ||
      state.robot_time - state.session_start_time < params.start_guard) {
    ++state.counters.commands_guarded;
    return Admission::kGuarded;
  }
  const double t = echoedTime(state, command.utime);
  if (std::isnan(t)) {
    ++state.counters.commands_stale;
    return Admission::kStale;
  }
  state.command = command;
  state.command_valid = true;
  state.command_time = t;
  ++state.command_id;
  ++state.counters.commands_accepted;
  return Admission::kAccepted;
}

StepStatus step(const DriverParams& params, const DriverInput& input, DriverState& state,
                DriverOutput& output) {
  KITT_DEMAND(input.msr != nullptr);
  const MsrData& msr = *input.msr;
  Counters& c = state.counters;

  // ---- sequence and session ------------------------------------------------------------
  int d = 1;
  bool new_session = !state.session_active;
  if (state.session_active) {
    d = sequenceDistance(state.last_seq, msr.head.send_seq_count);
    const double host_gap = static_cast<double>(input.host_time_us - state.last_host_us) * 1e-6;
    const double back = static_cast<double>(state.last_timestamp) -
                        static_cast<double>(msr.intf.timestamp);
    bool implausible = false;
    if (host_gap > params.link_timeout || back > kRestartTimeJump) {
      new_session = true;
    } else if (d <= 0 && d >= -kReorderWindow) {
      // Duplicate or older datagram: answer it (the KRC expects one answer per datagram) with
      // the previous answer, which is within one step of the KRC's set-point; do not publish.
      if (d == 0) {
        ++c.datagrams_duplicate;
      } else {
        ++c.datagrams_late;
      }
      output.answer = state.last_answer;
      return StepStatus::kRepeated;
    } else if (d < 0 || d > kMaxSequenceGap || !plausible(params, msr, state, d)) {
      implausible = true;
    }
    if (implausible) {
      ++c.datagrams_implausible;
      if (++state.implausible_run < kImplausibleRun) {
        output.answer = state.last_answer;
        return StepStatus::kRepeated;
      }
      new_session = true;
    }
  }
  if (new_session) {
    startSession(params, state, msr, input.host_time_us);
    d = 1;
  } else {
    c.datagrams_lost += d - 1;
    state.robot_time = reconstructTime(state, msr, d);
  }
  state.implausible_run = 0;
  state.last_seq = msr.head.send_seq_count;
  state.last_timestamp = msr.intf.timestamp;
  state.last_host_us = input.host_time_us;

  // ---- robot clock mapped to host time --------------------------------------------------
  const double sample = static_cast<double>(input.host_time_us) * 1e-6 - state.robot_time;
  if (!new_session) {
    state.clock_offset = params.clock_filter * state.clock_offset + (1.0 - params.clock_filter) * sample;
  }
  int64_t utime = std::llround((state.robot_time + state.clock_offset) * 1e6);
  if (utime <= state.last_utime) utime = state.last_utime + 1;
  state.last_utime = utime;
  pushEcho(state, utime, state.robot_time);

  // ---- measurement -> status ------------------------------------------------------------
  const double msr_dt = d * static_cast<double>(msr.intf.desired_msr_sample_time);
  const double cycle = static_cast<double>(msr.intf.desired_cmd_sample_time);
  const double rc = 1.0 / (2.0 * std::numbers::pi * params.velocity_cutoff);
  const double alpha = msr_dt / (msr_dt + rc);
  core::RobotStatus& st = output.status;
  st.resize(kNumJoints);
  st.utime = utime;
  for (int j = 0; j < kNumJoints; ++j) {
    const double q = static_cast<double>(msr.data.msr_jnt_pos[j]);
    st.q(j) = q;
    if (!new_session) {
      const double raw = (q - state.q_prev(j)) / msr_dt;
      state.qd(j) += alpha * (raw - state.qd(j));
    }
    state.q_prev(j) = q;
    st.qd(j) = state.qd(j);
    st.q_ipo(j) = static_cast<double>(msr.data.cmd_jnt_pos[j]);
    st.tau(j) = static_cast<double>(msr.data.msr_jnt_trq[j]);
    st.tau_ext(j) = params.ext_torque_sign * static_cast<double>(msr.data.est_ext_jnt_trq[j]);
  }

  // ---- interface state and handshake ----------------------------------------------------
  const State fri_state = toState(msr.intf.state);
  const Quality quality = toQuality(msr.intf.quality);
  if (state.desired_strategy == 0) state.desired_strategy = params.strategy;
  const bool strategy_ready = strategyReady(msr, state.desired_strategy);
  state.krl_request = handshakeRequest(params, fri_state, quality, strategy_ready, state);
  // cmdFlags and the meaning of the answer follow the KRC's active strategy, which changes in
  // monitor mode only.
  const bool impedance = toControl(msr.robot.control) == Control::kJointImpedance;

  // ---- command decision -------------------------------------------------------------------
  const bool commanding = fri_state == State::kCmd && drivesOk(msr);
  // A position or impedance command is used while younger than this (robot time).
  const double max_age = std::max(params.command_timeout, 2.0 * cycle) + 1e-9;
  const bool was_following = state.following;
  core::JointVector target(kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) target(j) = mirrorOf(msr, j);
  HoldReason reason = HoldReason::kNone;

  if (!commanding) {
    reason = fri_state == State::kCmd ? HoldReason::kDrivesOff : HoldReason::kNotCommandMode;
    state.following = false;
  } else {
    updateTrip(params, msr, state);
    if (state.command_valid && state.robot_time - state.command_time > max_age) {
      state.command_valid = false;
      ++c.commands_stale;
    }
    if (state.tripped) {
      reason = HoldReason::kExtTorqueTrip;
      state.following = false;
    } else if (!state.command_valid) {
      reason = HoldReason::kNoCommand;
      state.following = false;
    } else {
      core::JointVector wanted(kNumJoints);
      bool clamped = false;
      for (int j = 0; j < kNumJoints; ++j) {
        const double lo = params.lower(j) + params.limit_margin;
        const double hi = params.upper(j) - params.limit_margin;
        wanted(j) = std::clamp(state.command.q(j), lo, hi);
        if (wanted(j) != state.command.q(j)) clamped = true;
      }
      if (!state.following) {
        const double distance = (wanted - target).cwiseAbs().maxCoeff();
        if (distance <= params.engage_tolerance) {
          state.following = true;
        } else if (state.command_id_far != state.command_id) {
          state.command_id_far = state.command_id;
          ++c.commands_far;
        }
      }
      if (state.following) {
        if (clamped && state.command_id_clamped != state.command_id) {
          state.command_id_clamped = state.command_id;
          ++c.commands_clamped;
        }
        target = wanted;
      } else {
        reason = HoldReason::kNotEngaged;
      }
    }
    if (was_following && !state.following) ++c.hold_events;
    if (impedance) {
      // Holding in joint impedance: the set-point goes to where the arm was when the hold
      // began (it may have been moving under the hand at zero stiffness), not to the KRC's
      // set-point, which a zero-stiffness arm may have left far behind.
      if (!state.following) {
        if (!state.hold_latched) {
          for (int j = 0; j < kNumJoints; ++j) {
            state.hold_position(j) =
                std::clamp(static_cast<double>(msr.data.msr_jnt_pos[j]),
                           params.lower(j) + params.limit_margin,
                           params.upper(j) - params.limit_margin);
          }
          state.hold_latched = true;
        }
        target = state.hold_position;
      } else {
        state.hold_latched = false;
      }
    }

    // Per-cycle step: within one step of the KRC's set-point and of the previous answer.
    bool limited = false;
    for (int j = 0; j < kNumJoints; ++j) {
      const double step_max = maxStep(params, j, cycle);
      const double mirror = mirrorOf(msr, j);
      double lo = std::max(mirror, state.last_sent(j)) - step_max;
      double hi = std::min(mirror, state.last_sent(j)) + step_max;
      if (lo > hi) lo = hi = 0.5 * (mirror + state.last_sent(j));
      const double v = std::clamp(target(j), lo, hi);
      if (v != target(j)) limited = true;
      target(j) = v;
    }
    if (limited && state.following && state.command_id_step != state.command_id) {
      state.command_id_step = state.command_id;
      ++c.commands_step_limited;
    }
  }
  state.commanding = commanding;
  state.hold_reason = reason;
  if (!commanding) state.hold_latched = false;
  if (impedance) {
    if (state.impedance_valid && state.robot_time - state.impedance_time > max_age) {
      state.impedance_valid = false;
    }
    impedanceAnswer(params, msr, commanding,
                    state.following && state.impedance_valid &&
                        state.impedance.strategy == kKrlStrategyJointImpedance,
                    cycle, state);
  } else {
    state.last_sent_stiffness.setZero();
    state.last_sent_damping.setZero();
    state.last_sent_torque.setZero();
  }

  // ---- answer ---------------------------------------------------------------------------------
  CmdData& a = output.answer;
  a = CmdData{};
  a.krl.int_data[kKrlStrategySlot - 1] = state.desired_strategy;
  a.krl.int_data[kKrlRequestSlot - 1] = state.krl_request;
  // cmdFlags may change in monitor mode only: they follow robot.control (see above).
  a.cmd.cmd_flags = impedance ? flags::kJointImpedance : flags::kJntPos;
  for (int j = 0; j < kNumJoints; ++j) a.cmd.jnt_pos[j] = static_cast<float>(target(j));
  if (impedance) {
    for (int j = 0; j < kNumJoints; ++j) {
      a.cmd.jnt_stiffness[j] = static_cast<float>(state.last_sent_stiffness(j));
      a.cmd.jnt_damping[j] = static_cast<float>(state.last_sent_damping(j));
      a.cmd.add_jnt_trq[j] = static_cast<float>(state.last_sent_torque(j));
    }
  }
  for (int j = 0; j < kNumJoints; ++j) state.last_sent(j) = static_cast<double>(a.cmd.jnt_pos[j]);
  state.last_answer = a;

  for (int j = 0; j < kNumJoints; ++j) {
    // The contract of LWR_STATUS: the KRC's total set-point (cmdJntPos + cmdJntPosFriOffset).
    st.q_cmd(j) = mirrorOf(msr, j);
    st.tau_cmd(j) = state.last_sent_torque(j);  // the added torque (0 in strategy 10)
  }
  output.fri_state = fri_state;
  output.quality = quality;
  output.cycle = cycle;
  double min_step = maxStep(params, 0, cycle);
  for (int j = 1; j < kNumJoints; ++j) min_step = std::min(min_step, maxStep(params, j, cycle));
  output.max_step = min_step;
  output.hold_reason = reason;
  output.holding = reason != HoldReason::kNone;
  output.krl_strategy = msr.krl.int_data[kKrlStrategySlot - 1];
  output.desired_strategy = state.desired_strategy;
  output.stiffness_min = impedance ? state.last_sent_stiffness.minCoeff() : 0.0;
  output.stiffness_max = impedance ? state.last_sent_stiffness.maxCoeff() : 0.0;
  output.damping_max = impedance ? state.last_sent_damping.maxCoeff() : 0.0;
  return StepStatus::kAnswered;
}

}  // namespace kitt::fri
