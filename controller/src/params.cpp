#include "kitt/controller/params.hpp"

#include <cmath>
#include <sstream>

#include "kitt/core/check.hpp"

namespace kitt::controller {

std::string describeParam(const std::string& field, double value, const std::string& limit) {
  std::ostringstream s;
  s << "controller parameter '" << field << "' = " << value << ": expected " << limit;
  return s.str();
}

namespace {

// Every check of validate(), as (ok, field, value, limit); the first failure is reported.
template <typename F>
bool forEachCheck(const ControllerParams& p, int n, F&& fail) {
  auto positive = [&](const char* field, double v) {
    return (std::isfinite(v) && v > 0.0) || fail(field, v, "a finite value > 0");
  };
  auto nonnegative = [&](const char* field, double v) {
    return (std::isfinite(v) && v >= 0.0) || fail(field, v, "a finite value >= 0");
  };
  bool ok = nonnegative("fi", p.fi) && nonnegative("fs", p.fs) &&
            (p.fs >= p.fi || fail("fs", p.fs, "fs >= fi")) &&
            nonnegative("hysteresis", p.hysteresis) &&
            (p.hysteresis <= p.fi || fail("hysteresis", p.hysteresis, "hysteresis <= fi")) &&
            nonnegative("c", p.c) && nonnegative("ic_deadband", p.ic_deadband) &&
            nonnegative("ic_time_constant", p.ic_time_constant) &&
            nonnegative("k_ee", p.k_ee) && nonnegative("k_ori", p.k_ori) &&
            nonnegative("k_ns", p.k_ns) && nonnegative("k_hold", p.k_hold) &&
            positive("ik_eps", p.ik_eps) &&
            ((p.ttc.order >= 0 && p.ttc.order <= kMaxTtcOrder) ||
             fail("ttc_order", p.ttc.order, "0..6")) &&
            positive("ttc_pole", p.ttc.pole) && positive("force_eps", p.force.eps) &&
            positive("same_point_tolerance", p.force.same_point_tolerance) &&
            nonnegative("residual_margin", p.force.residual_margin) &&
            ((p.velocity_scale > 0.0 && p.velocity_scale <= 1.0) ||
             fail("velocity_scale", p.velocity_scale, "0 < value <= 1")) &&
            (p.velocity_scale <= p.max_velocity_scale ||
             fail("velocity_scale", p.velocity_scale,
                  "at most the robot configuration's limits.velocity_scale")) &&
            positive("max_acceleration", p.max_acceleration) &&
            nonnegative("position_margin", p.position_margin) && positive("max_dt", p.max_dt) &&
            positive("step_budget", p.step_budget) &&
            (p.status_decimation >= 1 || fail("status_decimation", p.status_decimation, ">= 1")) &&
            positive("approach_speed", p.approach_speed) &&
            nonnegative("approach_min_time", p.approach_min_time) &&
            positive("home_speed", p.home_speed) &&
            nonnegative("home_min_time", p.home_min_time) &&
            nonnegative("touch_release_time", p.touch_release_time) &&
            nonnegative("min_correction_time", p.min_correction_time) &&
            nonnegative("offset_release_time", p.offset_release_time) &&
            nonnegative("tare_time", p.tare_time) &&
            ((p.tare_time <= 10.0) || fail("tare_time", p.tare_time, "<= 10 s")) &&
            positive("tare_sigmas", p.tare_sigmas) &&
            positive("tare_rest_speed", p.tare_rest_speed) &&
            positive("tare_max_bias", p.tare_max_bias) &&
            (p.tare_max_wait >= p.tare_time ||
             fail("tare_max_wait", p.tare_max_wait, ">= tare_time")) &&
            positive("record_period", p.record_period) &&
            positive("max_record_time", p.max_record_time) &&
            (p.max_record_time / p.record_period <= 1e6 ||
             fail("max_record_time", p.max_record_time, "at most 1e6 samples")) &&
            nonnegative("setpoint_tolerance", p.setpoint_tolerance) &&
            nonnegative("setpoint_hold_time", p.setpoint_hold_time) &&
            nonnegative("impedance_stiffness", p.impedance_stiffness) &&
            nonnegative("impedance_damping_ratio", p.impedance_damping_ratio) &&
            nonnegative("impedance_rot_stiffness", p.impedance_rot_stiffness) &&
            nonnegative("impedance_rot_damping", p.impedance_rot_damping) &&
            nonnegative("impedance_joint_damping", p.impedance_joint_damping) &&
            nonnegative("teach_stiffness", p.teach_stiffness) &&
            ((p.teach_damping >= 0.0 && p.teach_damping <= 1.0) ||
             fail("teach_damping", p.teach_damping, "in [0, 1]")) &&
            positive("execute_stiffness", p.execute_stiffness) &&
            ((p.execute_damping >= 0.0 && p.execute_damping <= 1.0) ||
             fail("execute_damping", p.execute_damping, "in [0, 1]")) &&
            (p.force.torque_threshold.size() == n ||
             fail("contact_thresholds", static_cast<double>(p.force.torque_threshold.size()),
                  "one per joint")) &&
            (p.home.size() == n ||
             fail("home", static_cast<double>(p.home.size()), "one value per joint"));
  if (!ok) return false;
  for (int j = 0; j < n; ++j) {
    if (!positive("contact_thresholds", p.force.torque_threshold(j))) return false;
    if (!std::isfinite(p.home(j))) return fail("home", p.home(j), "finite");
  }
  return true;
}

}  // namespace

ControllerParams defaultParams(int num_joints) {
  ControllerParams p;
  p.force.torque_threshold = defaultTorqueThresholds(num_joints);
  p.home = core::JointVector::Zero(num_joints);
  return p;
}

void validate(const ControllerParams& params, int num_joints) {
  forEachCheck(params, num_joints, [](const char* field, double value, const char* limit) -> bool {
    throw core::ConfigError(describeParam(field, value, limit));
  });
}

bool validLive(const ControllerParams& params, int num_joints) {
  return forEachCheck(params, num_joints,
                      [](const char*, double, const char*) -> bool { return false; });
}

std::string liveProblem(const ControllerParams& params, int num_joints) {
  std::string problem;
  forEachCheck(params, num_joints, [&](const char* field, double value, const char* limit) {
    problem = describeParam(field, value, limit);
    return false;
  });
  return problem;
}

std::string setParamLimit(const std::string& name) {
  if (name == "status_decimation") return "an integer 1..1e6";
  if (name == "touch_targets" || name == "ee_offset_return") return "0 or 1";
  return "a finite value";
}

SetParamResult setParam(ControllerParams& p, const std::string& name, double v) {
  if (!std::isfinite(v)) return SetParamResult::kInvalidValue;
  struct Entry {
    const char* name;
    double ControllerParams::*field;
  };
  static constexpr Entry kDoubles[] = {
      {"fi", &ControllerParams::fi},
      {"fs", &ControllerParams::fs},
      {"hysteresis", &ControllerParams::hysteresis},
      {"c", &ControllerParams::c},
      {"ic_deadband", &ControllerParams::ic_deadband},
      {"ic_time_constant", &ControllerParams::ic_time_constant},
      {"k_ee", &ControllerParams::k_ee},
      {"k_ori", &ControllerParams::k_ori},
      {"k_ns", &ControllerParams::k_ns},
      {"k_hold", &ControllerParams::k_hold},
      {"ik_eps", &ControllerParams::ik_eps},
      {"velocity_scale", &ControllerParams::velocity_scale},
      {"max_acceleration", &ControllerParams::max_acceleration},
      {"touch_release_time", &ControllerParams::touch_release_time},
      {"min_correction_time", &ControllerParams::min_correction_time},
      {"offset_release_time", &ControllerParams::offset_release_time},
      {"approach_speed", &ControllerParams::approach_speed},
      {"tare_time", &ControllerParams::tare_time},
      {"tare_sigmas", &ControllerParams::tare_sigmas},
      {"setpoint_tolerance", &ControllerParams::setpoint_tolerance},
      {"setpoint_hold_time", &ControllerParams::setpoint_hold_time},
      {"impedance_stiffness", &ControllerParams::impedance_stiffness},
      {"impedance_damping_ratio", &ControllerParams::impedance_damping_ratio},
      {"impedance_rot_stiffness", &ControllerParams::impedance_rot_stiffness},
      {"impedance_rot_damping", &ControllerParams::impedance_rot_damping},
  };
  for (const Entry& e : kDoubles) {
    if (name == e.name) {
      p.*(e.field) = v;
      return SetParamResult::kOk;
    }
  }
  if (name == "ttc_pole") {
    p.ttc.pole = v;
  } else if (name == "force_eps") {
    p.force.eps = v;
  } else if (name == "residual_margin") {
    p.force.residual_margin = v;
  } else if (name == "contact_threshold") {
    p.force.torque_threshold.setConstant(v);
  } else if (name.rfind("contact_threshold_", 0) == 0) {
    const std::string index = name.substr(18);
    if (index.size() != 1 && index.size() != 2) return SetParamResult::kUnknownName;
    for (char ch : index) {
      if (ch < '0' || ch > '9') return SetParamResult::kUnknownName;
    }
    const int j = std::stoi(index);
    if (j >= p.force.torque_threshold.size()) return SetParamResult::kUnknownName;
    p.force.torque_threshold(j) = v;
  } else if (name == "status_decimation") {
    if (v < 1.0 || v > 1e6 || v != std::floor(v)) return SetParamResult::kInvalidValue;
    p.status_decimation = static_cast<int>(v);
  } else if (name == "touch_targets") {
    if (v != 0.0 && v != 1.0) return SetParamResult::kInvalidValue;
    p.touch_targets = v != 0.0;
  } else if (name == "ee_offset_return") {
    if (v != 0.0 && v != 1.0) return SetParamResult::kInvalidValue;
    p.ee_offset_return = v != 0.0;
  } else {
    return SetParamResult::kUnknownName;
  }
  return SetParamResult::kOk;
}

}  // namespace kitt::controller
