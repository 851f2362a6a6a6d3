#pragma once
// Whether a small symmetric matrix minus a multiple of the identity is positive definite: the
// test that picks the undamped fast path of the damped inverses (prioritized_ik.cpp,
// force_estimation.cpp).

#include <cstddef>

#include <Eigen/Core>

namespace kitt::controller::detail {

/// True when G - shift I (m x m, symmetric, lower triangle read) is positive definite: the pivots
/// of its square-root-free Cholesky factorisation G - shift I = L D L^T (no pivoting) are all
/// positive. The same test as a successful Eigen::LLT, without its m square roots and without
/// keeping the factor, which the caller does not use. RT-safe: yes (fixed capacity, no
/// allocation).
template <typename Mat>
bool shiftedPositiveDefinite(const Mat& G, double shift) {
  static_assert(Mat::MaxRowsAtCompileTime != Eigen::Dynamic,
                "a fixed capacity keeps the test allocation-free");
  constexpr auto kMax = static_cast<std::size_t>(Mat::MaxRowsAtCompileTime);
  const int m = static_cast<int>(G.rows());
  // W(i, j) = L(i, j) D(j) for j < i; inv_d(j) = 1 / D(j).
  double W[kMax][kMax];
  double inv_d[kMax];
  for (int j = 0; j < m; ++j) {
    double dj = G(j, j) - shift;
    for (int k = 0; k < j; ++k) dj -= W[j][k] * W[j][k] * inv_d[k];
    // Written so that a NaN fails the test, as it fails Eigen's LLT.
    if (!(dj > 0.0)) return false;
    inv_d[j] = 1.0 / dj;
    for (int i = j + 1; i < m; ++i) {
      double w = G(i, j);
      for (int k = 0; k < j; ++k) w -= W[i][k] * W[j][k] * inv_d[k];
      W[i][j] = w;
    }
  }
  return true;
}

}  // namespace kitt::controller::detail
