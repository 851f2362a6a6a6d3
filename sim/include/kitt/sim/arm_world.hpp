#pragma once
/// @file
/// The simulated arm's physics behind one interface: what Simulator needs from an engine. Two
/// engines implement it: ReducedArm (kitt's own rigid-body dynamics in joint coordinates, the
/// default) and OdeArm (ODE 0.16's dWorldStep in body coordinates, the reference).
///
/// Sign conventions (both engines): angles, rates and torques follow the URDF (child relative to
/// parent, about +axis).

#include "kitt/core/dynamics.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"

namespace kitt::sim {

/// Build parameters shared by the engines.
struct ArmWorldParams {
  /// Margin between the URDF position limits (where commands are clamped) and the joint stops,
  /// rad: keeps the servo off the stops.
  double stop_margin = 0.02;
  /// Error reduction parameter of the stops (and, in ODE, of the hinge anchors), 0..1: a joint
  /// past its stop is driven back by erp * (penetration) per step.
  double erp = 0.5;
  /// Constraint force mixing of the rows that have none of their own (ODE's world CFM; the
  /// reduced engine solves those rows exactly). ODE's default 1e-10 softens the hinge rows
  /// enough to put up to 3e-5 Nm of error into the feedback torques at rest (measured at the LWR
  /// home pose); the error scales with CFM, and 1e-13 keeps it below 1e-7 Nm.
  double cfm = 1e-13;
  /// Gravity, world frame, m/s^2.
  core::Vector3 gravity_W = core::kGravityW;
};

/// What drives the joints during one step. Every vector has size n.
struct ArmActuation {
  /// Motor row: target joint rate (rad/s), bound on the motor torque (Nm; 0 = no motor row) and
  /// motor CFM (0 = hard: the target rate is met whenever the bound allows; c > 0 makes the row
  /// an implicit damper of 1/c Nm s/rad on the new velocity, toward the target rate).
  core::JointVector motor_velocity;
  core::JointVector motor_max_torque;
  core::JointVector motor_cfm;
  /// Torque added about each joint (Nm), e.g. gravity compensation.
  core::JointVector added_torque;

  /// Size every vector to @p n, all zero (no motor, no torque).
  void reset(int n);
};

/// The checks both engines make of the model and the start pose.
/// @throws core::ConfigError for a moving body without positive mass or with an inertia that is
///   not positive definite, or a @p q0 of the wrong size, not finite or outside the position
///   limits (the message names the link or joint, the value and the limit).
void validateArm(const core::KinematicModel& model, const core::JointVector& q0);

/// One serial arm's world. Threads: one object belongs to one thread.
class ArmWorld {
 public:
  virtual ~ArmWorld() = default;

  virtual int numJoints() const = 0;

  /// Apply @p act and advance the world by @p h (s). Forces added with addForce() since the last
  /// step act during this step and are then cleared. RT-safe: yes.
  virtual void step(const ArmActuation& act, double h) = 0;

  /// Add force @p f_W (N, world) at point @p p_BP (m, body frame of model body @p body, 1..n)
  /// for the next step. RT-safe: yes.
  virtual void addForce(int body, const core::Vector3& p_BP, const core::Vector3& f_W) = 0;

  /// Joint angles (rad, continuous across +-pi) and rates (rad/s). RT-safe: yes.
  virtual const core::JointVector& angles() const = 0;
  virtual void rates(core::JointVector& qd) const = 0;

  /// Joint torques of the last step's constraint rows (motor and stops), Nm; the torques added
  /// with added_torque are not included. RT-safe: yes.
  virtual void feedbackTorques(core::JointVector& tau) const = 0;

  /// World position (m) and velocity (m/s) of point @p p_BP fixed in model body @p body.
  virtual core::Vector3 pointPosition(int body, const core::Vector3& p_BP) const = 0;
  virtual core::Vector3 pointVelocity(int body, const core::Vector3& p_BP) const = 0;

  /// True when the state is finite.
  virtual bool finite() const = 0;
};

}  // namespace kitt::sim
