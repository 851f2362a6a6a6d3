#include "kitt/controller/prioritized_ik.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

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
  // Fixed-size kernels for the task sizes the controller uses (6: T_ee; 3: T_ic, the null-space
  // and orientation tasks): the symmetric eigensolver is several times faster on fixed-size
  // matrices than on dynamic ones with a fixed capacity. Any other size takes the same kernel on
  // dynamic matrices of capacity kMaxTaskDim (still no allocation). Products are lazy
  // (coefficient-wise): at these sizes Eigen's blocked matrix product costs more than the
  // arithmetic.
  switch (m) {
    case 3: return addLevelKernel<3>(J, x_dot);
    case 6: return addLevelKernel<6>(J, x_dot);
    default: return addLevelKernel<Eigen::Dynamic>(J, x_dot);
  }
}

template <int M>
LevelReport StackSolver::addLevelKernel(const TaskJacobian& J, const TaskVector& x_dot) {
  // M: the task size, or Eigen::Dynamic (m = J.rows() <= kMaxTaskDim).
  constexpr int kMax = M == Eigen::Dynamic ? kMaxTaskDim : M;
  using MatM = Eigen::Matrix<double, M, M, Eigen::ColMajor, kMax, kMax>;
  using VecM = Eigen::Matrix<double, M, 1, Eigen::ColMajor, kMax, 1>;
  using JacM = Eigen::Matrix<double, M, Eigen::Dynamic, Eigen::ColMajor, kMax, core::kMaxJoints>;
  const int m = static_cast<int>(J.rows());
  // Jt = J N; N is symmetric, so Jt's rows lie in the range of N and Jt^T y moves only within the
  // null space of the levels above.
  JacM Jt;
  Jt.noalias() = J.lazyProduct(N_);
  VecM r = x_dot;
  r.noalias() -= J.lazyProduct(qdot_);
  const MatM G = Jt.lazyProduct(Jt.transpose());
  const double eps2 = eps_ * eps_;
  LevelReport report;
  // Fast path: when G - eps^2 I is positive definite every sigma_i^2 > eps^2, nothing is damped
  // and the damped inverse is the exact one, Jt^# = Jt^T G^-1: two small Cholesky
  // factorisations instead of an eigendecomposition. Both paths give the same result there, so
  // the switch between them is continuous.
  const Eigen::LLT<MatM> shifted(G - eps2 * MatM::Identity(m, m));
  if (shifted.info() == Eigen::Success) {
    const Eigen::LLT<MatM> llt(G);
    const VecM y = llt.solve(r);
    qdot_.noalias() += Jt.transpose().lazyProduct(y);
    // N -= Jt^T G^-1 Jt = B B^T with B = (L^-1 Jt)^T.
    const JacM LinvJt = llt.matrixL().solve(Jt);
    N_.noalias() -= LinvJt.transpose().lazyProduct(LinvJt);
    report.sigma_min = eps_;  // a lower bound: sigma_min > eps
    report.damped = false;
    return report;
  }
  Eigen::SelfAdjointEigenSolver<MatM> eig;
  if constexpr (M == 3) {
    eig.computeDirect(G, Eigen::ComputeEigenvectors);  // closed form, several times faster
  } else {
    eig.compute(G, Eigen::ComputeEigenvectors);
  }
  const MatM& U = eig.eigenvectors();
  const VecM& s2 = eig.eigenvalues();
  // y = U D U^T r with D = diag(1 / max(sigma^2, eps^2)); B = Jt^T U sqrt(D) gives the projector
  // update N -= B B^T = Jt^# Jt in one symmetric rank-M product.
  VecM d;
  d.resize(m);
  for (int i = 0; i < m; ++i) d(i) = 1.0 / std::max(s2(i), eps2);
  const VecM y = U * d.cwiseProduct(U.transpose() * r);
  qdot_.noalias() += Jt.transpose().lazyProduct(y);
  Eigen::Matrix<double, Eigen::Dynamic, M, Eigen::ColMajor, core::kMaxJoints, kMax> B =
      Jt.transpose().lazyProduct(U);
  for (int i = 0; i < m; ++i) B.col(i) *= std::sqrt(d(i));
  N_.noalias() -= B.lazyProduct(B.transpose());
  report.sigma_min = std::sqrt(std::max(0.0, s2.minCoeff()));
  report.damped = s2.minCoeff() < eps2;
  return report;
}

}  // namespace kitt::controller
