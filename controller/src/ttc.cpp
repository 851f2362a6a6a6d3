#include "kitt/controller/ttc.hpp"

#include <cmath>

#include "kitt/core/check.hpp"

namespace kitt::controller {

TaskTransition::TaskTransition(int num_stacks, const TtcParams& params, int initial)
    : m_(num_stacks), s_(params.order), pole_(params.pole) {
  KITT_DEMAND(num_stacks >= 1 && num_stacks <= kMaxStacks);
  KITT_DEMAND(params.order >= 0 && params.order <= kMaxTtcOrder);
  KITT_DEMAND(params.pole > 0.0 && std::isfinite(params.pole));
  stages_.setZero(s_ + 1, m_);
  next_.setZero(s_ + 1, m_);
  phi_.setZero();
  gamma_.setZero();
  reset(initial);
}

void TaskTransition::reset(int initial) {
  KITT_DEMAND(initial >= 0 && initial < m_);
  stages_.setZero();
  stages_.col(initial).setOnes();
  w_ = stages_.row(s_).transpose();
}

void TaskTransition::setPole(double pole) {
  KITT_DEMAND(pole > 0.0 && std::isfinite(pole));
  pole_ = pole;
}

WeightVector TaskTransition::stage(int j) const {
  KITT_DEMAND(j >= 1 && j <= s_ + 1);
  return stages_.row(j - 1).transpose();
}

void TaskTransition::updateCoefficients(double dt) {
  const double a = pole_ * dt;
  const double e = std::exp(-a);
  // Poisson(a) probabilities P_r = e^{-a} a^r / r!, computed by the recurrence P_r = P_{r-1} a/r
  // (all positive).
  double p_r = e;
  for (int r = 0; r <= s_; ++r) {
    phi_(r) = p_r;
    p_r *= a / static_cast<double>(r + 1);
  }
  // Tails Gamma_j = sum_{r >= j} P_r as sums of positive terms, so Gamma_j >= 0 exactly. The
  // series beyond r = s+1 is summed until its terms no longer change the sum (a = p dt is small
  // in practice; for large a the loop still terminates after at most a few hundred terms because
  // the terms decay factorially once r > a).
  double tail = 0.0;
  {
    double term = p_r;  // P_{s+1}
    for (int r = s_ + 1; r < s_ + 1 + 400; ++r) {
      const double before = tail;
      tail += term;
      term *= a / static_cast<double>(r + 1);
      if (tail == before && static_cast<double>(r) > a) break;
    }
  }
  gamma_(s_ + 1) = tail;
  for (int j = s_; j >= 0; --j) gamma_(j) = gamma_(j + 1) + phi_(j);
  coeff_dt_ = dt;
  coeff_pole_ = pole_;
}

void TaskTransition::step(int desired, double dt) {
  KITT_DEMAND(desired >= 0 && desired < m_);
  if (!(dt > 0.0)) return;
  if (dt != coeff_dt_ || pole_ != coeff_pole_) updateCoefficients(dt);
  // Stage j (1-based) from stages 1..j and the input: y_j <- sum_{k=1..j} Phi_{j-k} y_k +
  // Gamma_j w_d. Row index j-1 in stages_.
  for (int j = 1; j <= s_ + 1; ++j) {
    auto row = next_.row(j - 1);
    row.setZero();
    for (int k = 1; k <= j; ++k) row += phi_(j - k) * stages_.row(k - 1);
    row(desired) += gamma_(j);
  }
  stages_.swap(next_);
  w_ = stages_.row(s_).transpose();
}

}  // namespace kitt::controller
