#pragma once
/// @file
/// The guided check of the external-torque sign (docs/real-robot.md, step 5): before kitt-fri
/// asks for command mode the first time, the operator pushes the flange in a stated direction
/// with a stated force and holds it. The estimated flange force f = (J J^T + l^2 I)^-1 J tau_ext
/// (tau_ext = J^T f as kitt-fri publishes it, after --ext-torque-sign; J the flange's geometric
/// Jacobian in the base frame, from the URDF at the measured configuration) is projected on the
/// direction: at least `force` along it for `hold` seconds passes; at least `force` against it
/// for `hold` seconds is a wrong sign, latched: kitt-fri never engages (a wrong sign makes every
/// compliant mode push into the person). Weaker or sideways pushes do neither.
///
/// A pure step on plain structs (the node calls it per datagram in monitor mode). RT-safe: yes,
/// with KinematicData and the Jacobian preallocated (no allocation, no throw).

#include <cstdint>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"

namespace kitt::fri {

struct SignCheckParams {
  bool enabled = false;
  core::Vector3 direction_W = core::Vector3(0.0, 0.0, -1.0);  ///< unit, base frame ("down")
  double force = 10.0;  ///< N, (0, 200]
  double hold = 0.5;    ///< s, (0, 10]

  /// Direction from a name: up, down, +x, -x, +y, -y, +z, -z (base frame).
  /// @throws core::ConfigError naming the value and the allowed names.
  static core::Vector3 directionFromName(const std::string& name);
  /// @throws core::ConfigError naming the field, value and limit.
  void validate() const;
};

enum class SignCheckStatus : int8_t {
  kOff = 0,       ///< not asked for
  kWaiting = 1,   ///< waiting for the push
  kPassed = 2,    ///< the push was seen with the right sign
  kWrongSign = 3, ///< the push was seen with the wrong sign (latched)
};
const char* toString(SignCheckStatus status);

struct SignCheckState {
  SignCheckStatus status = SignCheckStatus::kOff;
  double along = 0.0;         ///< N, the estimated force along the direction, last step
  double since = -1.0;        ///< s (robot time) the current push began; -1: none
  int sign = 0;               ///< +1 along, -1 against, 0 neither (the current push)
};

/// One step: @p q (rad) and @p tau_ext (Nm, as published) at robot time @p t (s); @p data and
/// @p J_WT are scratch sized for @p model. Returns the status. RT-safe: yes.
SignCheckStatus signCheckStep(const SignCheckParams& params, const core::KinematicModel& model,
                              core::KinematicData& data, core::Jacobian6& J_WT,
                              const core::JointVector& q, const core::JointVector& tau_ext,
                              double t, SignCheckState& state);

}  // namespace kitt::fri
