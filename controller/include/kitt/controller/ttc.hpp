#pragma once
/// @file
/// Task Transition Control (An and Lee, ICRA 2015; Saveriano et al., ICRA 2015, Sec. IV-A,
/// Eqs. (1)-(5)): the joint velocity is q_dot = sum_i w_i q_dot_i over the IK solutions q_dot_i of
/// whole task stacks, and the barycentric coordinates w follow the (s+1)-th order linear system
///
///   w^(s+1) = -sum_{j=1..s} k_j w^(j) + k_0 (w_d - w),   w_d in {e_1, ..., e_m},
///
/// started at rest on the simplex. We choose the gains of a repeated real pole p,
/// (lambda + p)^(s+1) = lambda^(s+1) + k_s lambda^s + ... + k_0, i.e. k_j = C(s+1, j) p^(s+1-j):
/// the system is then the cascade of s+1 identical first-order lags p / (sigma + p), whose impulse
/// response p^(s+1) t^s e^(-p t) / s! is positive (no overshoot). The step response from rest is
/// the Poisson tail P(Poisson(p t) >= s + 1): a switch is 99 % complete after 6.64 / p (s = 1),
/// 8.41 / p (s = 2), 10.05 / p (s = 3) seconds.
///
/// Discretisation (exact, and exactly on the simplex). Stage states y_1..y_{s+1} (each a vector
/// over the m stacks), y_0 := w_d, w := y_{s+1}, with y_j' = p (y_{j-1} - y_j). For an input held
/// over one step dt, the exact transition of the chain is, with a = p dt,
///
///   y_j <- sum_{k=1..j} Phi_{j-k} y_k + Gamma_j w_d,
///   Phi_r = e^{-a} a^r / r!              (the Poisson(a) probabilities),
///   Gamma_j = sum_{r >= j} e^{-a} a^r / r!  (the Poisson(a) tail).
///
/// Proof that w stays on the simplex for any dt > 0 and any sequence of desired stacks, including
/// a change in the middle of a transition:
/// - Non-negativity: Phi_r > 0 and Gamma_j >= 0 (a tail sum of positive terms, computed as such,
///   never as 1 - partial sum), and w_d >= 0. Each new stage is a sum of products of
///   non-negative numbers, and rounding never makes such a sum negative. By induction every stage
///   is >= 0, in floating point too.
/// - Sum: row j of the transition, sum_{k<=j} Phi_{j-k} + Gamma_j, is sum_{r>=0} of the Poisson
///   probabilities = 1. The same linear map acts on every stack's component, so the stage sums
///   S_j = 1^T y_j obey S_j <- sum_k Phi_{j-k} S_k + Gamma_j (1^T w_d = 1): S = 1 is a fixed
///   point and, since the map on S is a contraction (spectral radius e^{-a} < 1), rounding
///   errors do not accumulate (they stay below a few ulp / (1 - e^{-a})).
/// - Hence each stage, and w = y_{s+1}, is a convex combination of the initial vertex and of the
///   commanded vertices: w in the simplex, and ||q_dot|| <= sum_i w_i ||q_dot_i|| <=
///   max_i ||q_dot_i|| (triangle inequality), the bound of Theorem 1.
/// - Smoothness: y_j' = p (y_{j-1} - y_j) gives w^(k) = p^k sum_{i=0..k} (-1)^i C(k, i) y_{s+1-i}.
///   For k <= s this involves the stages y_1..y_{s+1} only, which are continuous; only w^(s+1)
///   sees y_0 = w_d, which jumps at a switch. So w is C^s, |w_i^(k)| <= (2p)^k (stages lie in
///   [0, 1]), and a switch causes no jump in q_dot beyond those of the q_dot_i themselves. The
///   discrete states are the exact samples of this continuous system (input held per step).
///
/// RT-safe: step(), weights(), reset() do not allocate or throw.

#include "kitt/core/types.hpp"

namespace kitt::controller {

/// Largest number of stacks and largest order s supported.
inline constexpr int kMaxStacks = 6;
inline constexpr int kMaxTtcOrder = 6;

/// Parameters of the weight dynamics.
struct TtcParams {
  int order = 2;       ///< s >= 0: w is C^s
  double pole = 10.0;  ///< p > 0, 1/s: repeated real pole (99 % of a switch in 0.84 s at s = 2)
};

/// Weight vector over the stacks, size m.
using WeightVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxStacks, 1>;

/// The barycentric-coordinate filter.
class TaskTransition {
 public:
  /// @param num_stacks m in 1..kMaxStacks; @param initial the stack active at rest.
  /// @pre params.order in 0..kMaxTtcOrder, params.pole > 0 (abort otherwise: check at setup).
  TaskTransition(int num_stacks, const TtcParams& params, int initial);

  /// Put the filter at rest on vertex e_initial (all stages equal). RT-safe: yes.
  void reset(int initial);

  /// Advance by dt >= 0 s with the desired stack @p desired held over the step. dt = 0 leaves
  /// the state unchanged. RT-safe: yes (coefficients are recomputed only when dt or the pole
  /// change).
  void step(int desired, double dt);

  /// Change the pole (live). Continuous: the state is kept. @pre pole > 0.
  void setPole(double pole);

  const WeightVector& weights() const { return w_; }
  int numStacks() const { return m_; }
  int order() const { return s_; }
  double pole() const { return pole_; }
  /// Stage j (1..s+1) of the chain, for tests.
  WeightVector stage(int j) const;

 private:
  void updateCoefficients(double dt);

  int m_;
  int s_;
  double pole_;
  double coeff_dt_ = -1.0;
  double coeff_pole_ = -1.0;
  // stages_(j-1, i): stage j of stack i.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, kMaxTtcOrder + 1,
                kMaxStacks>
      stages_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, kMaxTtcOrder + 1,
                kMaxStacks>
      next_;
  Eigen::Matrix<double, kMaxTtcOrder + 1, 1> phi_;    // Phi_r, r = 0..s
  Eigen::Matrix<double, kMaxTtcOrder + 2, 1> gamma_;  // Gamma_j, j = 0..s+1
  WeightVector w_;
};

}  // namespace kitt::controller
