#pragma once
/// @file
/// The arm as an ODE 0.16 world: one body per moving body of a core::KinematicModel, placed at
/// its centre of mass with the model's mass and inertia, hinge joints with the URDF axes and
/// position stops, gravity on, no collision (forces are applied directly, so no geoms exist and
/// adjacent links cannot collide). Stepped with dWorldStep (deterministic: no randomness, unlike
/// dWorldQuickStep, whose constraint reordering uses a process-global random seed).
///
/// Sign conventions: every hinge is attached (child, parent), so angles, rates and motor torques
/// follow the URDF (child relative to parent, about +axis).
///
/// Threads: one OdeArm belongs to one thread; ODE objects have no locking.

#include <vector>

#include <ode/ode.h>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"
#include "kitt/sim/arm_world.hpp"

namespace kitt::sim {

/// Build parameters of the ODE world (the engines' common parameters).
using OdeArmParams = ArmWorldParams;

/// ODE world of one serial arm.
class OdeArm final : public ArmWorld {
 public:
  /// Build the world with the arm at @p q0 (rad, size n; hinge angles read q0).
  /// @throws core::ConfigError for a body without positive mass, a q0 of the wrong size or
  ///   outside the position limits, or a non-finite q0. RT-safe: no.
  OdeArm(const core::KinematicModel& model, const core::JointVector& q0,
         const OdeArmParams& params = {});
  ~OdeArm();
  OdeArm(const OdeArm&) = delete;
  OdeArm& operator=(const OdeArm&) = delete;

  int numJoints() const override { return n_; }

  /// Apply @p act and advance the world by @p h (s). Body forces added with addForce() since
  /// the last step act during this step and are then cleared (ODE clears its accumulators).
  /// RT-safe: yes (ODE's dWorldStep uses its own preallocated stack after the first steps).
  void step(const ArmActuation& act, double h) override;

  /// Add force @p f_W (N, world) at point @p p_BP (m, body frame of model body @p body, 1..n)
  /// for the next step. RT-safe: yes.
  void addForce(int body, const core::Vector3& p_BP, const core::Vector3& f_W) override;

  /// Joint angles (rad, unwrapped across steps so continuous joints do not jump at +-pi) and
  /// rates (rad/s). RT-safe: yes.
  const core::JointVector& angles() const override { return q_; }
  void rates(core::JointVector& qd) const override;

  /// Joint torques of the last step's constraint rows (motor and stops), Nm, from ODE's joint
  /// feedback: tau_j = axis . (t1 + (c1 - anchor) x f1). ODE reports the force f1 and torque t1
  /// at the child body's centre of mass c1; the moment about the hinge needs the shift to the
  /// anchor (reference note: the COM->anchor correction). Torques added with added_torque are
  /// not included. RT-safe: yes.
  void feedbackTorques(core::JointVector& tau) const override;

  /// World position (m) and velocity (m/s) of point @p p_BP fixed in model body @p body.
  core::Vector3 pointPosition(int body, const core::Vector3& p_BP) const override;
  core::Vector3 pointVelocity(int body, const core::Vector3& p_BP) const override;

  /// True when every body's position, rotation and velocity is finite.
  bool finite() const override;

 private:
  void updateAngles();
  void placeBodies(const core::KinematicData& kin);

  int n_ = 0;
  double world_cfm_ = 1e-13;
  dWorldID world_ = nullptr;
  std::vector<dBodyID> bodies_;  // index b - 1 for model body b
  std::vector<dJointID> joints_;
  std::vector<dJointFeedback> feedback_;
  std::vector<core::Vector3> com_B_;  // centre of mass of each model body, body frame
  core::JointVector q_;
};

}  // namespace kitt::sim
