#pragma once
// Helpers shared by the sim unit tests: the two test robots and command builders.

#include <string>

#include "kitt/core/kinematics.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::sim::testing {

inline core::KinematicModel lwrModel() {
  return core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
}

inline core::KinematicModel testArmModel() {
  return core::KinematicModel::fromUrdfFile(test::sourcePath("robots/test_arm7.urdf"), "base",
                                            "tool");
}

/// Home pose of robots/lwr4plus.yaml.
inline core::JointVector lwrHome() {
  core::JointVector q(7);
  q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  return q;
}

/// Home pose of robots/test_arm7.yaml.
inline core::JointVector testArmHome() {
  core::JointVector q(7);
  q << 0.2, 0.5, 0.1, -0.8, 0.3, 0.6, 0.0;
  return q;
}

/// Input carrying a position command answering the simulator's current status.
inline SimInput positionInput(const Simulator& sim, const core::JointVector& q) {
  SimInput in;
  in.has_command = true;
  in.command.resize(sim.numJoints());
  in.command.utime = sim.utime();
  in.command.has_position = true;
  in.command.q = q;
  return in;
}

/// Input carrying a torque command answering the simulator's current status.
inline SimInput torqueInput(const Simulator& sim, const core::JointVector& tau) {
  SimInput in;
  in.has_command = true;
  in.command.resize(sim.numJoints());
  in.command.utime = sim.utime();
  in.command.has_torque = true;
  in.command.tau = tau;
  return in;
}

/// Step until the start-up guard is over, commanding the current position.
inline void passGuard(Simulator& sim) {
  while (static_cast<double>(sim.utime()) < sim.params().start_guard * 1e6) {
    sim.step(positionInput(sim, sim.output().status.q));
  }
}

}  // namespace kitt::sim::testing
