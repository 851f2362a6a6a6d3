#include "kitt/core/robot_state.hpp"

#include "kitt/core/check.hpp"

namespace kitt::core {

void RobotStatus::resize(int n) {
  KITT_DEMAND(n >= 0 && n <= kMaxJoints);
  q.setZero(n);
  qd.setZero(n);
  q_cmd.setZero(n);
  q_ipo.setZero(n);
  tau.setZero(n);
  tau_cmd.setZero(n);
  tau_ext.setZero(n);
}

void JointCommand::resize(int n) {
  KITT_DEMAND(n >= 0 && n <= kMaxJoints);
  q.setZero(n);
  tau.setZero(n);
}

const char* toString(DecodeStatus status) {
  switch (status) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kWrongJointCount: return "wrong_joint_count";
    case DecodeStatus::kSizeMismatch: return "size_mismatch";
    case DecodeStatus::kNonFinite: return "non_finite";
    case DecodeStatus::kBadTime: return "bad_time";
    case DecodeStatus::kNoContent: return "no_content";
  }
  return "unknown";
}

}  // namespace kitt::core
