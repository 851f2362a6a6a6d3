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

}  // namespace kitt::core
