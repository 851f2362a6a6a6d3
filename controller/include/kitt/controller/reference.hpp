#pragma once
/// @file
/// Reference trajectories of the controller: a learned primitive's samples interpolated to the
/// control cycle by cubic Hermite splines, and quintic (minimum-jerk profile) point-to-point
/// segments for approach and homing.

#include <string>
#include <vector>

#include "kitt/core/types.hpp"

namespace kitt::controller {

/// A primitive as executed: samples of position (m) and velocity (m/s) at a fixed period, robot
/// base frame. `body` and `p_BP` say which point it moves (the flange for "ee").
struct PrimitiveTrajectory {
  std::string name;
  int version = 0;
  int body = -1;                                 ///< model body of the point
  core::Vector3 p_BP = core::Vector3::Zero();    ///< the point in that body's frame, m
  core::Vector3 point_in_link = core::Vector3::Zero();  ///< as received (link frame), m
  double sample_period = 0.01;                   ///< s
  std::vector<core::Vector3> position;           ///< m
  std::vector<core::Vector3> velocity;           ///< m/s

  bool empty() const { return position.size() < 2; }
  /// Duration (num_samples - 1) * sample_period, s.
  double duration() const;
};

/// Position and velocity at time @p t (s from the start) by cubic Hermite interpolation of the
/// samples; before 0 the first sample, after the end the last sample with zero velocity.
/// @pre !traj.empty(). RT-safe: yes.
void sampleHermite(const PrimitiveTrajectory& traj, double t, core::Vector3& x, core::Vector3& v);

/// Quintic time scaling s(u) = 10u^3 - 15u^4 + 6u^5 on u = t / T clamped to [0, 1]; returns s and
/// ds/dt. T > 0. RT-safe: yes.
void quinticScaling(double t, double T, double& s, double& s_dot);

}  // namespace kitt::controller
