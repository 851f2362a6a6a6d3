#include "kitt/sim/arm_world.hpp"

#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "kitt/core/check.hpp"

namespace kitt::sim {

void ArmActuation::reset(int n) {
  motor_velocity.setZero(n);
  motor_max_torque.setZero(n);
  motor_cfm.setZero(n);
  added_torque.setZero(n);
}

void validateArm(const core::KinematicModel& model, const core::JointVector& q0) {
  const std::string& src = model.source();
  if (q0.size() != model.numJoints()) {
    throw core::ConfigError(src + ": start pose has " + std::to_string(q0.size()) +
                            " values, the chain has " + std::to_string(model.numJoints()) +
                            " joints");
  }
  for (int j = 0; j < model.numJoints(); ++j) {
    const core::JointLimits& l = model.jointLimits(j);
    if (!std::isfinite(q0(j)) || q0(j) < l.lower || q0(j) > l.upper) {
      throw core::ConfigError(src + ": start pose of joint '" + model.jointName(j) + "' is " +
                              std::to_string(q0(j)) + " rad, outside [" +
                              std::to_string(l.lower) + ", " + std::to_string(l.upper) + "]");
    }
  }
  for (int b = 1; b < model.numBodies(); ++b) {
    const core::BodyInertial& in = model.bodyInertial(b);
    if (!(in.mass > 0.0)) {
      throw core::ConfigError(src + ": link '" + model.bodyName(b) + "' has mass " +
                              std::to_string(in.mass) +
                              " kg; the simulator needs a positive mass and inertia on every "
                              "moving link");
    }
    const Eigen::SelfAdjointEigenSolver<core::Matrix3> eig(in.I_Bcom_B);
    if (!(eig.eigenvalues().minCoeff() > 0.0)) {
      throw core::ConfigError(src + ": link '" + model.bodyName(b) +
                              "' has an inertia that is not positive definite (smallest "
                              "eigenvalue " + std::to_string(eig.eigenvalues().minCoeff()) + ")");
    }
  }
}

}  // namespace kitt::sim
