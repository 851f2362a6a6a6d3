#pragma once
/// @file
/// How far the simulated robot and human are from the ideal ones (a scenario's `sensing:` block,
/// scenarios/README.md; kitt-sim --sensing): the errors of the external-torque estimate, the
/// difference between the arm and the model the KRC (and kitt) believe in, the jitter of the
/// cycle, and a human hand that grips anywhere along a link, trembles and reacts late.
///
/// Ideal sensing (the default) is the simulator as it was: a noise-free momentum observer on the
/// exact model, a 1 ms cycle, the hand at the scenario's contact point acting at once.
///
/// Realistic sensing (the preset `realistic`; each value can be overridden, the reasons are in
/// sim/README.md, "Sensing"):
/// - the published tau_ext carries a constant bias per joint, uniform in +-torque_bias, and white
///   Gaussian noise of standard deviation torque_noise (KUKA's estimate is reported to be off by
///   about +-1.5 Nm without a tool: the bias, 3 sigma of noise and the model error below stay
///   inside it in the start pose of ./kitt demo);
/// - the simulated arm carries a payload at the flange that the observer's model (the URDF) does
///   not have, and each link's mass and inertia differ from the URDF's by a factor 1 + u, u
///   uniform in +-inertia_error: the observer, the torque mode's gravity compensation and the
///   controller all use the URDF, the physics uses the perturbed arm;
/// - each cycle lasts dt + u, u uniform in +-cycle_jitter, rounded to the microsecond (the
///   status utime says how long it lasted, as on the real robot);
/// - the hand holds the link grip_along of the link's length nearer its joint than the
///   scenario's point and steers the scenario's point from there (the force acts at the grip,
///   the targets are the point's), adds a tremor of `tremor` N per axis at about tremor_hz, and
///   decides (when to start, whether the robot follows, when the target is reached) on what it
///   saw reaction_delay ago; its grip (the spring-damper) acts at once, as a hand's tissue does.
/// Every random value comes from one seeded generator (`seed`): a run is reproducible.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"

namespace kitt::sim {

/// The simulated human's departures from the scripted hand.
struct HandRealism {
  double grip_along = 0.0;      ///< fraction of the link's segment, from its end toward its joint
  double tremor = 0.0;          ///< N per axis (amplitude)
  double tremor_hz = 9.0;       ///< Hz, centre of the tremor's frequencies (each axis +-10 %)
  double reaction_delay = 0.0;  ///< s
};

/// The sensing block. Units SI.
struct SensingParams {
  std::string preset = "ideal";  ///< "ideal", "realistic" or "custom" (shown on SIM_WORLD)
  uint64_t seed = 1;
  double torque_bias = 0.0;      ///< Nm, bound of each joint's constant bias
  double torque_noise = 0.0;     ///< Nm, standard deviation of the white noise
  double payload_mass = 0.0;     ///< kg, carried at the flange, unknown to the model
  core::Vector3 payload_com = core::Vector3::Zero();  ///< its centre of mass, tip link frame, m
  double inertia_error = 0.0;    ///< relative bound of each link's mass and inertia error
  double cycle_jitter = 0.0;     ///< s, bound of each cycle's deviation from dt
  HandRealism hand;

  /// True when every departure is zero (the simulator is then exactly the ideal one).
  bool ideal() const;
  /// One line for logs and SIM_WORLD, e.g. "realistic (seed 1, bias 1 Nm, noise 0.1 Nm, ...)".
  std::string describe() const;
};

/// The ideal preset (all zero).
SensingParams idealSensing();
/// The realistic preset (values and reasons: sim/README.md).
SensingParams realisticSensing();
/// The preset called @p name ("ideal" or "realistic").
/// @throws core::ConfigError naming @p field and the value otherwise.
SensingParams sensingPreset(const std::string& name, const std::string& field = "sensing");

/// Check every field. @throws core::ConfigError naming @p source, the field, the value and the
/// limit (bias <= 10 Nm, noise <= 5 Nm, payload <= 20 kg within 1 m of the flange, inertia
/// error < 0.5, jitter < dt / 2, grip in [0, 1], tremor <= 20 N at 1..30 Hz, delay <= 1 s).
void validateSensing(const SensingParams& sensing, double dt, const std::string& source);

/// The arm the physics simulates: @p model with the payload lumped into the tip body and each
/// link's inertia scaled (seeded by sensing.seed). Equal to @p model for ideal sensing.
/// RT-safe: no.
core::KinematicModel physicalArm(const core::KinematicModel& model, const SensingParams& sensing);

/// The per-cycle random errors (allocation-free after construction).
class SensingNoise {
 public:
  SensingNoise(const SensingParams& sensing, int num_joints);

  /// Add the bias and the noise of this cycle to @p tau_ext (Nm). RT-safe: yes.
  void corruptTorques(core::JointVector& tau_ext);
  /// Length of the next cycle, µs (dt_us when there is no jitter, always >= 1). RT-safe: yes.
  int64_t cycleUs(int64_t dt_us);
  /// The hand's tremor at time @p t (s), N, world axes. RT-safe: yes.
  core::Vector3 tremor(double t) const;
  /// The constant bias of each joint, Nm.
  const core::JointVector& bias() const { return bias_; }

 private:
  SensingParams params_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{-1.0, 1.0};
  core::JointVector bias_;
  core::Vector3 tremor_hz_ = core::Vector3::Zero();
  core::Vector3 tremor_phase_ = core::Vector3::Zero();
};

}  // namespace kitt::sim
