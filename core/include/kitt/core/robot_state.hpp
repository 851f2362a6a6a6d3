#pragma once
/// @file
/// Joint-level status and command of the arm as plain structs (the core side of LWR_STATUS and
/// LWR_COMMAND). Fixed capacity: copying and resizing never allocate (RT-safe).

#include <cstdint>

#include "kitt/core/types.hpp"

namespace kitt::core {

/// One joint-level status sample. Units: rad, rad/s, Nm; joint order base to tip.
struct RobotStatus {
  int64_t utime = 0;       ///< µs, the controller's clock
  JointVector q;           ///< measured positions, rad
  JointVector qd;          ///< estimated velocities, rad/s
  JointVector q_cmd;       ///< last commanded positions, rad
  JointVector q_ipo;       ///< interpolator positions, rad (NaN where unavailable)
  JointVector tau;         ///< measured joint torques, Nm (gravity included)
  JointVector tau_cmd;     ///< last commanded additional torques, Nm
  JointVector tau_ext;     ///< estimated external joint torques, Nm (tau_ext = J_c^T f_c)

  /// Size every vector to @p n joints, filled with zeros (no allocation for n <= kMaxJoints).
  void resize(int n);
  int numJoints() const { return static_cast<int>(q.size()); }
};

/// One joint-level command: positions (position mode) and/or additional torques (torque mode).
struct JointCommand {
  int64_t utime = 0;          ///< echo of the status utime it answers, µs
  bool has_position = false;  ///< q is meaningful (position mode)
  bool has_torque = false;    ///< tau is meaningful (torque mode)
  JointVector q;              ///< commanded positions, rad
  JointVector tau;            ///< additional torques, Nm

  void resize(int n);
};

/// Outcome of validating a message against a robot (kitt::codec's decoders; the FRI driver's
/// command admission takes it too, without the message types).
enum class DecodeStatus : uint8_t {
  kOk = 0,
  kWrongJointCount,  ///< num_joints (or num_torques) differs from the robot's joint count
  kSizeMismatch,     ///< an array's length differs from its declared count
  kNonFinite,        ///< NaN or Inf where a finite value is required
  kBadTime,          ///< utime < 0 (no valid sample yet)
  kNoContent,        ///< a command with neither positions nor torques
};

/// Short stable name of a status, for counters and logs ("ok", "wrong_joint_count", ...).
const char* toString(DecodeStatus status);

}  // namespace kitt::core
