#include "kitt/controller/prioritized_ik.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "kitt/core/check.hpp"
#include "positive_definite.hpp"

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
  exact_rank_ = n_;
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
  // More rows than the null space of the levels above has dimensions (T_ee below T_ic: 6 rows in
  // a 4-D null space; T_ic or T_ns below T_ee: 3 rows in a 1-D one): J N is rank deficient by
  // construction, so the M x M eigendecomposition below would always run, for directions that
  // contribute nothing. Solved instead in an orthonormal basis of that null space, where the
  // problem has only exact_rank_ unknowns.
  if (exact_rank_ >= 0 && m > exact_rank_) return addLevelInBasis(J, x_dot, last);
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
  // and the damped inverse is the exact one, Jt^# = Jt^T G^-1: a pivot test and one small
  // Cholesky factorisation instead of an eigendecomposition. Both paths give the same result there, so
  // the switch between them is continuous.
  if (detail::shiftedPositiveDefinite(G, eps2)) {
    const Eigen::LLT<MatM> llt(G);
    const VecM y = llt.solve(r);
    qdot_.noalias() += Jt.transpose().lazyProduct(y);
    report.sigma_min = eps_;  // a lower bound: sigma_min > eps
    report.damped = false;
    if (last) return report;
    // Every direction of Jt inverted exactly: N stays an orthogonal projector, m dimensions fewer
    // (rank Jt = m: all its singular values exceed eps).
    if (exact_rank_ >= 0) exact_rank_ -= m;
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
  exact_rank_ = -1;  // a damped direction is only partly removed: N is no projector any more
  Eigen::Matrix<double, Eigen::Dynamic, M, Eigen::ColMajor, core::kMaxJoints, kMax> B =
      Jt.transpose().lazyProduct(U);
  for (int i = 0; i < m; ++i) B.col(i) *= std::sqrt(d(i));
  N_.noalias() -= B.lazyProduct(B.transpose());
  return report;
}

LevelReport StackSolver::addLevelInBasis(const TaskJacobian& J, const TaskVector& x_dot,
                                         bool last) {
  // Fixed-size kernels for the null-space dimensions of the controller's stacks on a 7-joint
  // arm (1 below T_ee, 4 below T_ic), as for the task sizes.
  switch (exact_rank_) {
    case 1: return addLevelInBasisKernel<1>(J, x_dot, last);
    case 4: return addLevelInBasisKernel<4>(J, x_dot, last);
    default: return addLevelInBasisKernel<Eigen::Dynamic>(J, x_dot, last);
  }
}

template <int K>
LevelReport StackSolver::addLevelInBasisKernel(const TaskJacobian& J, const TaskVector& x_dot,
                                               bool last) {
  // N is an orthogonal projector of rank k = exact_rank_ < m (every level above took the exact
  // path). With Z (n x k, orthonormal columns) spanning its range, N = Z Z^T and Jt = J N =
  // A Z^T with A = J Z (m x k). If A^T A = V diag(sigma_i^2) V^T, the nonzero singular values of
  // Jt are the sigma_i and its damped inverse is
  //   Jt^# = Z V diag(1 / max(sigma_i^2, eps^2)) V^T A^T,
  // the formula of the header restricted to the k directions Jt can move; the m - k directions
  // outside its range contribute exactly nothing (in the M x M form they contributed rounding
  // noise of Jt times 1/eps^2).
  const int n = n_;
  const int k = exact_rank_;
  // K: the null space's dimension k, or Eigen::Dynamic (k < m <= kMaxTaskDim).
  constexpr int kMaxK = K == Eigen::Dynamic ? kMaxTaskDim : K;
  using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor,
                               core::kMaxJoints, core::kMaxJoints>;
  using Basis =
      Eigen::Matrix<double, Eigen::Dynamic, K, Eigen::ColMajor, core::kMaxJoints, kMaxK>;
  using MatK = Eigen::Matrix<double, K, K, Eigen::ColMajor, kMaxK, kMaxK>;
  using VecK = Eigen::Matrix<double, K, 1, Eigen::ColMajor, kMaxK, 1>;
  first_ = false;
  LevelReport report;
  report.sigma_min = 0.0;  // the m - k directions outside the null space
  report.damped = true;
  if (k == 0) return report;  // nothing left to move: N = 0, and it stays so
  // Z by Gram-Schmidt on the columns of N with pivoting: after i vectors the remainder
  // N - z_1 z_1^T - ... is a projector of rank k - i whose largest diagonal entry (the squared
  // norm of its largest column) is at least (k - i) / n, so every pivot is well conditioned.
  Square R = N_;
  Basis Z(n, k);
  for (int i = 0; i < k; ++i) {
    int p = 0;
    R.diagonal().maxCoeff(&p);
    const double norm = std::sqrt(R(p, p));
    Z.col(i) = R.col(p) / norm;
    if (i + 1 < k) R.noalias() -= Z.col(i).lazyProduct(Z.col(i).transpose());
  }
  const TaskVector r = x_dot - J.lazyProduct(qdot_);
  Eigen::Matrix<double, Eigen::Dynamic, K, Eigen::ColMajor, kMaxTaskDim, kMaxK> A;
  A.noalias() = J.lazyProduct(Z);
  const MatK H = A.transpose().lazyProduct(A);
  const VecK b = A.transpose().lazyProduct(r);
  const double eps2 = eps_ * eps_;
  VecK y;
  // As in the kernel: no direction damped when H - eps^2 I is positive definite; both paths agree
  // there.
  bool all_exact = false;
  MatK V;
  VecK s2;
  VecK d;
  if (detail::shiftedPositiveDefinite(H, eps2)) {
    y = Eigen::LLT<MatK>(H).solve(b);
    all_exact = true;
  } else {
    if (k == 1) {
      V.setOnes(1, 1);
      s2.setConstant(1, H(0, 0));
    } else {
      const Eigen::SelfAdjointEigenSolver<MatK> eig(H, Eigen::ComputeEigenvectors);
      V = eig.eigenvectors();
      s2 = eig.eigenvalues();
    }
    d.resize(k);
    for (int i = 0; i < k; ++i) d(i) = 1.0 / std::max(s2(i), eps2);
    y = V * d.cwiseProduct(V.transpose() * b);
  }
  qdot_.noalias() += Z.lazyProduct(y);
  if (last) return report;
  if (all_exact) {
    // Every direction in the range of N is taken: nothing is left for lower levels.
    N_.setZero(n, n);
    exact_rank_ = 0;
    return report;
  }
  // Jt^# Jt = Z V diag(sigma_i^2 d_i) V^T Z^T = B B^T.
  Basis B = Z.lazyProduct(V);
  for (int i = 0; i < k; ++i) B.col(i) *= std::sqrt(std::max(0.0, s2(i)) * d(i));
  N_.noalias() -= B.lazyProduct(B.transpose());
  exact_rank_ = -1;
  return report;
}

}  // namespace kitt::controller
