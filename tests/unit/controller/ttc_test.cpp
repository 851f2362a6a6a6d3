// Task Transition Control weights: on the simplex under any switching sequence, C^s, equal to
// the continuous system of the paper's Eq. (2) with repeated-pole gains, and the bound
// ||q_dot|| <= max_i ||q_dot_i||.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <random>
#include <vector>

#include "kitt/controller/ttc.hpp"
#include "kitt/test/allocation_counter.hpp"

namespace kitt::controller {
namespace {

double binomial(int n, int k) {
  double r = 1.0;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

TEST(Ttc, WeightsStayOnTheSimplexUnderRandomSwitching) {
  std::mt19937 rng(20150526);
  double worst_negative = 0.0;
  double worst_sum = 0.0;
  for (int trial = 0; trial < 1000; ++trial) {
    const int m = std::uniform_int_distribution<int>(2, kMaxStacks)(rng);
    TtcParams params;
    params.order = std::uniform_int_distribution<int>(0, 5)(rng);
    params.pole = std::exp(std::uniform_real_distribution<double>(std::log(0.5), std::log(500.0))(rng));
    const int initial = std::uniform_int_distribution<int>(0, m - 1)(rng);
    TaskTransition ttc(m, params, initial);
    int desired = initial;
    for (int k = 0; k < 1500; ++k) {
      // Switch with probability 2 % per step: many switches land mid-transition.
      if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.02) {
        desired = std::uniform_int_distribution<int>(0, m - 1)(rng);
      }
      // Any dt, including steps far longer than the time constant.
      const double dt = std::exp(std::uniform_real_distribution<double>(std::log(1e-5), std::log(0.2))(rng));
      ttc.step(desired, dt);
      for (int j = 1; j <= params.order + 1; ++j) {
        const WeightVector y = ttc.stage(j);
        worst_negative = std::min(worst_negative, y.minCoeff());
        worst_sum = std::max(worst_sum, std::abs(y.sum() - 1.0));
      }
    }
  }
  EXPECT_GE(worst_negative, 0.0);  // exactly non-negative, not only to 1e-12
  EXPECT_LE(worst_sum, 1e-12);
  RecordProperty("max_abs_sum_minus_one", std::to_string(worst_sum));
}

// Divided differences of order k of w are bounded by (2p)^k for k = 1..s+1: w and its first s
// derivatives have no jump (a jump of w^(k-1) would make the k-th difference ~ jump / dt^k).
TEST(Ttc, WeightsAreCsWithBoundedDerivatives) {
  std::mt19937 rng(11);
  const double dt = 1e-3;
  for (int trial = 0; trial < 1000; ++trial) {
    const int m = std::uniform_int_distribution<int>(2, 4)(rng);
    TtcParams params;
    params.order = std::uniform_int_distribution<int>(1, 3)(rng);
    params.pole = std::uniform_real_distribution<double>(2.0, 40.0)(rng);
    TaskTransition ttc(m, params, 0);
    const int s = params.order;
    std::deque<WeightVector> history;
    int desired = 0;
    double worst_ratio = 0.0;
    for (int k = 0; k < 600; ++k) {
      if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.01) {
        desired = std::uniform_int_distribution<int>(0, m - 1)(rng);
      }
      ttc.step(desired, dt);
      history.push_front(ttc.weights());
      if (static_cast<int>(history.size()) > s + 2) history.pop_back();
      for (int order = 1; order <= s + 1 && order < static_cast<int>(history.size()); ++order) {
        WeightVector diff = WeightVector::Zero(m);
        for (int i = 0; i <= order; ++i) {
          diff += ((i % 2 == 0) ? 1.0 : -1.0) * binomial(order, i) * history[static_cast<size_t>(i)];
        }
        const double derivative = diff.cwiseAbs().maxCoeff() / std::pow(dt, order);
        worst_ratio = std::max(worst_ratio, derivative / std::pow(2.0 * params.pole, order));
      }
    }
    ASSERT_LE(worst_ratio, 1.0 + 1e-6) << "trial " << trial << " s=" << s << " p=" << params.pole;
  }
}

// Eq. (2) with k_j = C(s+1, j) p^(s+1-j), integrated with RK4 at a fine step, equals the exact
// discrete filter at the sample times (the discretisation is exact, not an approximation).
TEST(Ttc, MatchesTheContinuousSystemOfEquationTwo) {
  for (int s = 0; s <= 4; ++s) {
    const double p = 8.0;
    const int m = 3;
    TtcParams params{s, p};
    TaskTransition ttc(m, params, 0);
    // State x = [w, w', ..., w^(s)] per stack, from rest at e_0.
    std::vector<Eigen::VectorXd> x(static_cast<size_t>(s + 1), Eigen::VectorXd::Zero(m));
    x[0](0) = 1.0;
    auto rhs = [&](const std::vector<Eigen::VectorXd>& state, const Eigen::VectorXd& wd) {
      std::vector<Eigen::VectorXd> d(state.size());
      for (int j = 0; j < s; ++j) d[static_cast<size_t>(j)] = state[static_cast<size_t>(j + 1)];
      Eigen::VectorXd top = std::pow(p, s + 1) * (wd - state[0]);
      for (int j = 1; j <= s; ++j) {
        top -= binomial(s + 1, j) * std::pow(p, s + 1 - j) * state[static_cast<size_t>(j)];
      }
      d[static_cast<size_t>(s)] = top;
      return d;
    };
    const double dt = 2e-3;
    const int substeps = 200;
    const double h = dt / substeps;
    double worst = 0.0;
    int desired = 0;
    for (int k = 0; k < 800; ++k) {
      if (k == 50) desired = 2;
      if (k == 130) desired = 1;  // mid-transition
      if (k == 400) desired = 0;
      Eigen::VectorXd wd = Eigen::VectorXd::Zero(m);
      wd(desired) = 1.0;
      for (int i = 0; i < substeps; ++i) {
        auto add = [](const std::vector<Eigen::VectorXd>& a, const std::vector<Eigen::VectorXd>& b, double c) {
          std::vector<Eigen::VectorXd> r(a.size());
          for (size_t j = 0; j < a.size(); ++j) r[j] = a[j] + c * b[j];
          return r;
        };
        const auto k1 = rhs(x, wd);
        const auto k2 = rhs(add(x, k1, h / 2), wd);
        const auto k3 = rhs(add(x, k2, h / 2), wd);
        const auto k4 = rhs(add(x, k3, h), wd);
        for (size_t j = 0; j < x.size(); ++j) x[j] += h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
      }
      ttc.step(desired, dt);
      worst = std::max(worst, (ttc.weights() - x[0]).cwiseAbs().maxCoeff());
    }
    EXPECT_LE(worst, 1e-9) << "s = " << s;
  }
}

TEST(Ttc, SingleSwitchFromRestIsMonotoneAndSettlesAtThePoissonQuantile) {
  const double p = 20.0;
  const double dt = 1e-3;
  TaskTransition ttc(3, TtcParams{2, p}, 0);
  double previous = 0.0;
  double t99 = -1.0;
  for (int k = 1; k <= 2000; ++k) {
    ttc.step(2, dt);
    const double w = ttc.weights()(2);
    ASSERT_GE(w, previous);
    ASSERT_LE(w, 1.0);
    previous = w;
    if (t99 < 0 && w >= 0.99) t99 = k * dt;
  }
  // 99 % of a cascade of 3 lags: Poisson tail P(N(pt) >= 3) = 0.99 at p t = 8.41.
  EXPECT_NEAR(t99, 8.406 / p, 2e-3);
}

TEST(Ttc, BlendedVelocityIsBoundedByTheLargestStackVelocity) {
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  double worst = -1.0;
  for (int trial = 0; trial < 1000; ++trial) {
    const int m = std::uniform_int_distribution<int>(2, 4)(rng);
    TaskTransition ttc(m, TtcParams{2, 15.0}, 0);
    int desired = 0;
    for (int k = 0; k < 200; ++k) {
      if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.05) {
        desired = std::uniform_int_distribution<int>(0, m - 1)(rng);
      }
      ttc.step(desired, 1e-3);
      Eigen::VectorXd blend = Eigen::VectorXd::Zero(7);
      double largest = 0.0;
      for (int i = 0; i < m; ++i) {
        Eigen::VectorXd qd(7);
        for (int j = 0; j < 7; ++j) qd(j) = normal(rng);
        largest = std::max(largest, qd.norm());
        blend += ttc.weights()(i) * qd;
      }
      worst = std::max(worst, blend.norm() - largest);
    }
  }
  EXPECT_LE(worst, 1e-12);
}

TEST(Ttc, StepDoesNotAllocate) {
  TaskTransition ttc(3, TtcParams{2, 20.0}, 0);
  test::AllocationCounter counter;
  for (int k = 0; k < 10000; ++k) {
    ttc.step((k / 700) % 3, k % 3 == 0 ? 1e-3 : 2e-3);
    ttc.setPole(k % 2 == 0 ? 20.0 : 25.0);
  }
  EXPECT_EQ(counter.allocations(), 0);
}

}  // namespace
}  // namespace kitt::controller
