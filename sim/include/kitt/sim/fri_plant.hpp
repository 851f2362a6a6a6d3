#pragma once
/// @file
/// FriPlant: the Simulator as the joint model of the KRC emulator (kitt::fri::Plant), so that
/// `kitt-sim --fri HOST:PORT` plays the robot side of FRI 1.x toward a kitt-fri driver.
///
/// step(dt, q_set) runs round(dt / SimParams::dt) simulator steps (at least one), each with a
/// position command q_set (rad) stamped with the simulator's current utime, so the Simulator's
/// stale rule never fires; its start-up guard, clamping and step limits still apply. Pushes
/// queued with addPush() start with the next simulator step.
///
/// measure() reports (SI): q, tau (gravity included) and tau_ext (momentum observer,
/// tau_ext = J^T f, f applied to the robot) from the latest status; the wrench is the estimated
/// external wrench at the tip ([f; m], N and Nm, world = robot base frame, moment about the
/// tip origin); X_tcp is the tip (flange) pose in the base frame; J is the geometric Jacobian
/// ([v; w], base frame) of the tip origin.
///
/// Joint impedance (KRL strategy 30) needs the simulator in torque mode (supportsImpedance()).
/// stepImpedance models the two cases kitt uses, not the whole law: when every joint's
/// stiffness is 0 (gravity compensation: hand guiding, the Fig. 6 torques), the simulator's
/// torque mode with the added torques (the KRC's normalised damping is 0 at zero stiffness);
/// otherwise the simulator's stiff position servo at q_set. An explicit spring on the model's
/// light wrist links (no rotor inertia: 7e-5 kg m^2 about a7) is unstable at the simulator's
/// step for any useful stiffness (1000 Nm/rad: omega dt = 3.8), so a stiff joint stands for the
/// servo; the KRC emulator's SimplePlant models the law itself. step() (strategy 10) is the
/// position servo in both simulator modes.
///
/// Only 7-joint chains (FRI 1.x is the LWR's). Construction allocates; step(),
/// stepImpedance() and addPush() do not (RT-safe as Simulator::step); not thread-safe.

#include "kitt/core/kinematics.hpp"
#include "kitt/fri/emulator.hpp"
#include "kitt/sim/simulator.hpp"

namespace kitt::sim {

class FriPlant : public fri::Plant {
 public:
  /// @param sim the simulator to drive (must outlive the plant).
  /// @throws core::ConfigError when the simulator has not fri::kNumJoints joints.
  explicit FriPlant(Simulator& sim);

  void step(double dt, const fri::JointArray& q_set) override;
  bool supportsImpedance() const override { return sim_.params().mode == ControlMode::kTorque; }
  void stepImpedance(double dt, const fri::JointArray& q_set,
                     const fri::JointImpedance& impedance) override;
  void measure(fri::PlantMeasurement& out) const override;

  /// Queue a push for the next simulator step. @return false when kMaxPushes are queued.
  bool addPush(const Push& push);

  const Simulator& simulator() const { return sim_; }
  /// Simulator steps run so far.
  int64_t steps() const { return steps_; }

 private:
  void updateKinematics();
  void run(double dt);

  Simulator& sim_;
  SimInput input_;
  core::KinematicData kin_;
  core::Jacobian6 J_;
  int64_t steps_ = 0;
};

}  // namespace kitt::sim
