#include "kitt/controller/prioritized_ik.hpp"

#include <algorithm>
#include <cmath>

#include "kitt/core/check.hpp"

namespace kitt::controller {

StackSolver::StackSolver(int num_joints, double eps) : n_(num_joints), eps_(eps) {
  KITT_DEMAND(num_joints >= 1 && num_joints <= core::kMaxJoints);
  KITT_DEMAND(eps > 0.0);
  reset();
}

void StackSolver::setEps(double eps) {
  KITT_DEMAND(eps > 0.0);
  eps_ = eps;
}

void StackSolver::reset() {
  qdot_.setZero(n_);
  N_.setIdentity(n_, n_);
}

LevelReport StackSolver::addLevel(const TaskJacobian& J, const TaskVector& x_dot) {
  const int m = static_cast<int>(J.rows());
  KITT_DEMAND(m >= 1 && m <= kMaxTaskDim && J.cols() == n_ && x_dot.size() == m);
  // Jt = J N; N is symmetric, so Jt's rows lie in the range of N and Jt^T y moves only within the
  // null space of the levels above.
  Jt_.noalias() = J * N_;
  residual_ = x_dot;
  residual_.noalias() -= J * qdot_;
  G_.noalias() = Jt_ * Jt_.transpose();
  eig_.compute(G_, Eigen::ComputeEigenvectors);
  const auto& U = eig_.eigenvectors();
  const auto& s2 = eig_.eigenvalues();
  const double eps2 = eps_ * eps_;
  // y = U D U^T r with D = diag(1 / max(sigma^2, eps^2)); B = Jt^T U sqrt(D) gives the projector
  // update N -= B B^T = Jt^# Jt in one symmetric rank-m product.
  y_.noalias() = U.transpose() * residual_;
  double s2_min = s2(0);
  for (int i = 0; i < m; ++i) {
    const double d = 1.0 / std::max(s2(i), eps2);
    y_(i) *= d;
    s2_min = std::min(s2_min, s2(i));
  }
  residual_.noalias() = U * y_;
  qdot_.noalias() += Jt_.transpose() * residual_;
  B_.noalias() = Jt_.transpose() * U;
  for (int i = 0; i < m; ++i) B_.col(i) *= 1.0 / std::sqrt(std::max(s2(i), eps2));
  N_.noalias() -= B_ * B_.transpose();
  LevelReport report;
  report.sigma_min = std::sqrt(std::max(0.0, s2_min));
  report.damped = s2_min < eps2;
  return report;
}

}  // namespace kitt::controller
