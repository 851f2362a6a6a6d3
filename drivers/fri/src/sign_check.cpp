#include "kitt/fri/sign_check.hpp"

#include <cmath>
#include <string>

#include "kitt/core/check.hpp"

namespace kitt::fri {

core::Vector3 SignCheckParams::directionFromName(const std::string& name) {
  if (name == "up" || name == "+z") return {0.0, 0.0, 1.0};
  if (name == "down" || name == "-z") return {0.0, 0.0, -1.0};
  if (name == "+x") return {1.0, 0.0, 0.0};
  if (name == "-x") return {-1.0, 0.0, 0.0};
  if (name == "+y") return {0.0, 1.0, 0.0};
  if (name == "-y") return {0.0, -1.0, 0.0};
  throw core::ConfigError("kitt-fri: --sign-check = '" + name +
                          "' is invalid: expected up, down, +x, -x, +y, -y, +z or -z");
}

void SignCheckParams::validate() const {
  if (!enabled) return;
  if (!(std::fabs(direction_W.norm() - 1.0) < 1e-9)) {
    throw core::ConfigError("kitt-fri: sign check direction has norm " +
                            std::to_string(direction_W.norm()) + ": expected a unit vector");
  }
  if (!(force > 0.0 && force <= 200.0)) {
    throw core::ConfigError("kitt-fri: --sign-check-force = " + std::to_string(force) +
                            " N is invalid: expected (0, 200] N");
  }
  if (!(hold > 0.0 && hold <= 10.0)) {
    throw core::ConfigError("kitt-fri: --sign-check-hold = " + std::to_string(hold) +
                            " s is invalid: expected (0, 10] s");
  }
}

const char* toString(SignCheckStatus status) {
  switch (status) {
    case SignCheckStatus::kOff: return "off";
    case SignCheckStatus::kWaiting: return "waiting_for_push";
    case SignCheckStatus::kPassed: return "passed";
    case SignCheckStatus::kWrongSign: return "wrong_sign";
  }
  return "unknown";
}

SignCheckStatus signCheckStep(const SignCheckParams& params, const core::KinematicModel& model,
                              core::KinematicData& data, core::Jacobian6& J_WT,
                              const core::JointVector& q, const core::JointVector& tau_ext,
                              double t, SignCheckState& state) {
  if (!params.enabled) return state.status = SignCheckStatus::kOff;
  if (state.status == SignCheckStatus::kPassed || state.status == SignCheckStatus::kWrongSign) {
    return state.status;
  }
  state.status = SignCheckStatus::kWaiting;
  if (!q.allFinite() || !tau_ext.allFinite()) return state.status;
  core::forwardKinematics(model, data, q);
  core::tipJacobian(model, data, J_WT);
  const core::Vector6 w = core::wrenchFromJointTorques(J_WT, tau_ext);
  state.along = w.head<3>().dot(params.direction_W);
  const int sign = state.along >= params.force ? 1 : state.along <= -params.force ? -1 : 0;
  if (sign != state.sign) {
    state.sign = sign;
    state.since = t;
  }
  if (sign != 0 && t - state.since >= params.hold) {
    state.status = sign > 0 ? SignCheckStatus::kPassed : SignCheckStatus::kWrongSign;
  }
  return state.status;
}

}  // namespace kitt::fri
