#pragma once
/// @file
/// Velocity-level inverse kinematics of one prioritized task stack T_1 > T_2 > ... (strict
/// priorities by successive null-space projection) with damped least squares near singularities.
///
/// For a stack with Jacobians J_k (m_k x n, m_k <= 6) and references x_dot_k, the solution is
/// built level by level (Siciliano and Slotine 1991; Nakamura 1987):
///
///   q_dot_0 = 0,  N_0 = I
///   Jt_k    = J_k N_{k-1}
///   q_dot_k = q_dot_{k-1} + Jt_k^# (x_dot_k - J_k q_dot_{k-1})
///   N_k     = N_{k-1} - Jt_k^# Jt_k
///
/// with the damped inverse A^# = A^T U diag(1 / max(sigma_i^2, eps^2)) U^T, where
/// A A^T = U diag(sigma_i^2) U^T. That is damped least squares with a damping chosen per singular
/// direction, lambda_i^2 = eps^2 - sigma_i^2 for sigma_i < eps and 0 otherwise:
/// - directions with sigma_i >= eps are inverted exactly (a feasible, well-conditioned top task is
///   met exactly, and N_k is there an exact orthogonal projector, so lower levels cannot disturb
///   it);
/// - directions with sigma_i < eps get the gain sigma_i / eps^2 <= 1 / eps, which goes to 0 with
///   sigma_i: every level's contribution is bounded by |residual| / eps at any configuration,
///   singular or not, and the map is continuous in the Jacobians (no jump at a rank change);
/// - the projector update uses the same inverse, so a damped direction is only partly removed
///   from the null space (continuity again, at the price of a small coupling in that direction).
///
/// A level with more rows than the remaining null space has dimensions (m > n - m_1 - ... when
/// every level above was undamped, e.g. the 6-D T_ee below the 3-D T_ic on a 7-joint arm) is
/// rank deficient by construction; it is solved in an orthonormal basis Z of that null space
/// (N = Z Z^T), where the same damped inverse needs only a (n - m_1 - ...)-sized
/// eigendecomposition, and reported as damped with sigma_min = 0.
///
/// Units: rows of a task are whatever the task uses (m/s for positions, rad/s for orientations);
/// eps has the units of the Jacobian's singular values (m/rad for positional rows, 1 for
/// rotational ones).

#include "kitt/core/types.hpp"

namespace kitt::controller {

/// Largest task dimension (a 6-D pose task).
inline constexpr int kMaxTaskDim = 6;

/// Task Jacobian, m x n (m <= 6), world frame rows as defined by the task.
using TaskJacobian =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxTaskDim,
                  core::kMaxJoints>;
/// Task-space vector, size m <= 6.
using TaskVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxTaskDim, 1>;

/// What one level of a stack saw: its smallest singular value after projection and whether any
/// direction was damped.
struct LevelReport {
  /// Smallest singular value of J_k N_{k-1} when the level is damped; eps (a lower bound) when
  /// it is not (the undamped fast path does not compute it).
  double sigma_min = 0.0;
  bool damped = false;     ///< sigma_min < eps
};

/// Solver state of one stack: the accumulated joint velocity and null-space projector.
/// Construct once (no allocation: fixed-capacity members), then reset() / addLevel() each cycle.
/// Copyable without allocation, so stacks that share a prefix can copy a solved prefix.
class StackSolver {
 public:
  /// @param num_joints n, 1..kMaxJoints. @param eps singular-value floor of the damped inverse
  ///   (> 0). @pre arguments in range (checked: abort on violation, a programmer error).
  StackSolver(int num_joints, double eps);

  /// Start an empty stack: q_dot = 0, N = I. RT-safe: yes.
  void reset();

  /// Append the next lower-priority task (J: m x n, x_dot: m, 1 <= m <= 6).
  /// @return what the level saw. RT-safe: yes (no allocation, no throw).
  LevelReport addLevel(const TaskJacobian& J, const TaskVector& x_dot);

  /// The same for the lowest-priority task of the stack: q_dot as addLevel's, bit for bit, but
  /// the projector update N_k, which no later level would use, is skipped (nullspace() then
  /// still holds N_{k-1}; addLevel() must not follow before reset()). RT-safe: yes.
  LevelReport addLastLevel(const TaskJacobian& J, const TaskVector& x_dot);

  /// Joint velocity of the levels added so far, rad/s.
  const core::JointVector& qdot() const { return qdot_; }
  /// Remaining null-space projector N_k (n x n, symmetric).
  const core::JointMatrix& nullspace() const { return N_; }

  void setEps(double eps);
  double eps() const { return eps_; }
  int numJoints() const { return n_; }

 private:
  LevelReport addLevelDispatch(const TaskJacobian& J, const TaskVector& x_dot, bool last);
  /// One level with M x M (or, M = Eigen::Dynamic, capacity-bounded) kernels.
  template <int M>
  LevelReport addLevelKernel(const TaskJacobian& J, const TaskVector& x_dot, bool last);
  /// A level with more rows than N has dimensions (m > exact_rank_ >= 0), solved in an
  /// orthonormal basis of N's range: exact_rank_ x exact_rank_ kernels.
  LevelReport addLevelInBasis(const TaskJacobian& J, const TaskVector& x_dot, bool last);
  template <int K>
  LevelReport addLevelInBasisKernel(const TaskJacobian& J, const TaskVector& x_dot, bool last);

  int n_;
  double eps_;
  bool first_ = true;  // no level yet: N = I and q_dot = 0 exactly
  // Rank of N while it is an exact orthogonal projector (every level so far undamped; n after
  // reset()), -1 once a damped level has only partly removed a direction.
  int exact_rank_ = 0;
  core::JointVector qdot_;
  core::JointMatrix N_;
};

}  // namespace kitt::controller
