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
  first_ = true;
}

LevelReport StackSolver::addLevel(const TaskJacobian& J, const TaskVector& x_dot) {
  return addLevelDispatch(J, x_dot, false);
}

LevelReport StackSolver::addLastLevel(const TaskJacobian& J, const TaskVector& x_dot) {
  return addLevelDispatch(J, x_dot, true);
}

LevelReport StackSolver::addLevelDispatch(const TaskJacobian& J, const TaskVector& x_dot,
                                          bool last) {
  const int m = static_cast<int>(J.rows());
  KITT_DEMAND(m >= 1 && m <= kMaxTaskDim && J.cols() == n_ && x_dot.size() == m);
  // Fixed-size kernels for the task sizes the controller uses (6: T_ee; 3: T_ic, the null-space
  // and orientation tasks): the symmetric eigensolver is several times faster on fixed-size
  // matrices than on dynamic ones with a fixed capacity. Any other size takes the same kernel on
  // dynamic matrices of capacity kMaxTaskDim (still no allocation). Products are lazy
  // (coefficient-wise): at these sizes Eigen's blocked matrix product costs more than the
  // arithmetic.
  switch (m) {
    case 3: return addLevelKernel<3>(J, x_dot, last);
    case 6: return addLevelKernel<6>(J, x_dot, last);
    default: return addLevelKernel<Eigen::Dynamic>(J, x_dot, last);
  }
}

template <int M>
LevelReport StackSolver::addLevelKernel(const TaskJacobian& J, const TaskVector& x_dot,
                                        bool last) {
  // M: the task size, or Eigen::Dynamic (m = J.rows() <= kMaxTaskDim).
  constexpr int kMax = M == Eigen::Dynamic ? kMaxTaskDim : M;
  using MatM = Eigen::Matrix<double, M, M, Eigen::ColMajor, kMax, kMax>;
  using VecM = Eigen::Matrix<double, M, 1, Eigen::ColMajor, kMax, 1>;
  using JacM = Eigen::Matrix<double, M, Eigen::Dynamic, Eigen::ColMajor, kMax, core::kMaxJoints>;
  const int m = static_cast<int>(J.rows());
  // Jt = J N; N is symmetric, so Jt's rows lie in the range of N and Jt^T y moves only within the
  // null space of the levels above.
  //
  // The arithmetic below is that of the plain Eigen expressions it replaced, operation for
  // operation (the recorded-behaviour replay compares commands bit for bit), only without the
  // work whose result is known: at the first level N = I and q_dot = 0, so J N = J and
  // x_dot - J q_dot = x_dot exactly (the products add only zeros); G = Jt Jt^T and the fast
  // path's projector update are symmetric coefficient for coefficient (each entry's products
  // commute and are summed in the same order), so one triangle is computed and mirrored; and
  // the last level of a stack skips the projector update nobody reads.
  const int n = n_;
  JacM Jt;
  VecM r = x_dot;
  if (first_) {
    Jt = J;
  } else {
    Jt.noalias() = J.lazyProduct(N_);
    r.noalias() -= J.lazyProduct(qdot_);
  }
  first_ = false;
  MatM G;
  if constexpr (M == Eigen::Dynamic) {
    // The sizes the controller never uses keep the plain product (GCC cannot see that the
    // loops below fill a run-time sized G and warns inside the eigensolver).
    G = Jt.lazyProduct(Jt.transpose());
  } else {
    for (int i = 0; i < m; ++i) {
      for (int j = i; j < m; ++j) {
        // Summed from k = 0 upwards, as Eigen's lazy product sums its inner dimension n.
        double g = Jt(i, 0) * Jt(j, 0);
        for (int k = 1; k < n; ++k) g += Jt(i, k) * Jt(j, k);
        G(i, j) = g;
        G(j, i) = g;
      }
    }
  }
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
    report.sigma_min = eps_;  // a lower bound: sigma_min > eps
    report.damped = false;
    if (last) return report;
    // N -= Jt^T G^-1 Jt = B B^T with B = (L^-1 Jt)^T; entry (i, j) is the dot product of
    // columns i and j of L^-1 Jt, the same reduction as the lazy product's coefficient.
    const JacM LinvJt = llt.matrixL().solve(Jt);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i <= j; ++i) {
        N_(i, j) -= LinvJt.transpose().row(i).transpose().cwiseProduct(LinvJt.col(j)).sum();
        N_(j, i) = N_(i, j);
      }
    }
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
  report.sigma_min = std::sqrt(std::max(0.0, s2.minCoeff()));
  report.damped = s2.minCoeff() < eps2;
  if (last) return report;
  Eigen::Matrix<double, Eigen::Dynamic, M, Eigen::ColMajor, core::kMaxJoints, kMax> B =
      Jt.transpose().lazyProduct(U);
  for (int i = 0; i < m; ++i) B.col(i) *= std::sqrt(d(i));
  N_.noalias() -= B.lazyProduct(B.transpose());
  return report;
}

}  // namespace kitt::controller
