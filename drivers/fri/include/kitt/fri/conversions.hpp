#pragma once
/// @file
/// Conversions between FRI's wire orders (float32, KUKA orders) and kitt's conventional SI
/// types (double, Eigen).
///
/// KUKA orders (friComm.h; the OROCOS lwr_fri component performs the same swaps):
/// - Jacobian rows X Y Z RZ RY RX; conventional rows are [v; w] = X Y Z RX RY RZ, so rows 3 and
///   5 swap. The frame is $STIFFNESS.TASKFRAME, and it is the geometric Jacobian.
/// - Force/torque vectors (estExtTcpFT, addTcpFT) Fx Fy Fz Tz Ty Tx; conventional Fx Fy Fz Tx
///   Ty Tz, so entries 3 and 5 swap.
/// - Cartesian frames: 12 floats, the top three rows of the homogeneous matrix, row-major:
///   [R11 R12 R13 px, R21 R22 R23 py, R31 R32 R33 pz], translation in metres.
/// Both swaps are involutions: the same permutation converts in either direction.
///
/// RT-safe: yes (fixed-size types, no allocation).

#include "kitt/core/types.hpp"
#include "kitt/fri/protocol.hpp"

namespace kitt::fri {

/// Index of the conventional row/entry k (0..5) in KUKA's order (3 <-> 5).
int kukaCartesianIndex(int conventional_index);

/// 6x7 Jacobian from the wire (rows X Y Z RZ RY RX) to conventional rows [v; w].
core::Jacobian6 jacobianFromKuka(const float (&jacobian)[kJacobianSize]);
/// Conventional 6x7 Jacobian [v; w] to the wire order. @pre J.cols() == kNumJoints.
void jacobianToKuka(const core::Jacobian6& J, float (&jacobian)[kJacobianSize]);

/// Force/torque from the wire (Fx Fy Fz Tz Ty Tx) to conventional [Fx Fy Fz Tx Ty Tz].
core::Vector6 wrenchFromKuka(const float (&ft)[kCartVecSize]);
/// Conventional wrench [Fx Fy Fz Tx Ty Tz] to the wire order.
void wrenchToKuka(const core::Vector6& wrench, float (&ft)[kCartVecSize]);

/// 3x4 row-major frame to a pose (rotation as stored, not re-orthonormalised).
core::Isometry3 frameFromKuka(const float (&frame)[kFrameSize]);
void frameToKuka(const core::Isometry3& X, float (&frame)[kFrameSize]);

/// 7x7 row-major mass matrix (kg m^2) to a JointMatrix.
core::JointMatrix massMatrixFromKuka(const float (&mass)[kMassMatrixSize]);

/// Seven float32 joint values to a JointVector (size 7) and back.
core::JointVector jointsFromKuka(const float (&values)[kNumJoints]);
void jointsToKuka(const core::JointVector& q, float (&values)[kNumJoints]);

}  // namespace kitt::fri
