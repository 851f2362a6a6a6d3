#pragma once
/// @file
/// Fixed-capacity Eigen types shared by every kitt component.
///
/// Joint-space quantities have a run-time size (the number of joints of the loaded chain) and a
/// compile-time capacity kMaxJoints, so they live on the stack or inline in their owner and never
/// touch the heap: resizing within the capacity does not allocate (RT-safe).

#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace kitt::core {

/// Largest number of movable joints a kinematic chain may have.
inline constexpr int kMaxJoints = 12;

/// Number of joints of the KUKA LWR 4+ (A1..A7).
inline constexpr int kLwrJoints = 7;

/// An int index (joint, link, sample; Eigen's and LCM's sizes are int) as a std container's
/// size_t index. Precondition: i >= 0. RT-safe.
constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }

/// A joint-space vector (rad, rad/s, Nm, ... as documented where used), size = number of joints.
using JointVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxJoints, 1>;

/// A joint-space matrix (e.g. a null-space projector or a mass matrix), n x n.
using JointMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxJoints, kMaxJoints>;

/// Geometric Jacobian, 6 x n, rows [linear velocity (m/s); angular velocity (rad/s)] per unit
/// joint velocity, both expressed in the world (robot base) frame.
using Jacobian6 = Eigen::Matrix<double, 6, Eigen::Dynamic, Eigen::ColMajor, 6, kMaxJoints>;

/// Positional Jacobian, 3 x n (linear velocity of a point, m/s per unit joint velocity, world).
using Jacobian3 = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::ColMajor, 3, kMaxJoints>;

using Vector3 = Eigen::Vector3d;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix3 = Eigen::Matrix3d;
using Isometry3 = Eigen::Isometry3d;

}  // namespace kitt::core
