#include "synthetic.hpp"

#include <cmath>
#include <numbers>
#include <random>

namespace kitt::learner::test {
namespace {

double minimumJerk(double u) { return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u); }

template <typename Path>
std::vector<Sequence> demos(int count, uint32_t seed, int samples, int dim, Path path) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> warp(-0.35, 0.35), amp(-0.1, 0.1), len(9.5, 10.5),
      end(-0.004, 0.004);
  std::normal_distribution<double> noise(0.0, 0.0005);
  std::vector<Sequence> out;
  for (int k = 0; k < count; ++k) {
    const double a = warp(rng), s = amp(rng);
    Eigen::VectorXd offset(dim);
    for (int d = 0; d < dim; ++d) offset(d) = end(rng);
    const int n = samples > 0 ? samples : static_cast<int>(std::lround(len(rng) / 0.01)) + 1;
    Sequence seq;
    seq.x.resize(dim, n);
    seq.t.resize(n);
    for (int j = 0; j < n; ++j) {
      const double tau = static_cast<double>(j) / (n - 1);
      // Monotone time warp: du/dtau = 1 + a cos(pi tau) > 0.
      const double u = tau + a * std::sin(std::numbers::pi * tau) / std::numbers::pi;
      seq.t(j) = 0.01 * j;
      Eigen::VectorXd x = path(u, s);
      for (int d = 0; d < dim; ++d) x(d) += offset(d) * minimumJerk(u) + noise(rng);
      seq.x.col(j) = x;
    }
    out.push_back(std::move(seq));
  }
  return out;
}

}  // namespace

Eigen::Vector3d pickPlaceNominal(double u) {
  const Eigen::Vector3d p0(-0.55, -0.15, 0.20), p1(-0.60, 0.14, 0.027);
  const double s = minimumJerk(u);
  Eigen::Vector3d p = p0 + s * (p1 - p0);
  p.x() += 0.06 * std::sin(std::numbers::pi * s);
  p.z() += 0.10 * std::sin(std::numbers::pi * s);
  return p;
}

std::vector<Sequence> pickPlaceDemos(int count, uint32_t seed, int samples) {
  return demos(count, seed, samples, 3, [](double u, double s) {
    Eigen::VectorXd p = pickPlaceNominal(u);
    p.z() += 0.10 * s * std::sin(std::numbers::pi * minimumJerk(u));
    return p;
  });
}

std::vector<Sequence> sCurveDemos(int count, uint32_t seed, int samples) {
  return demos(count, seed, samples, 2, [](double u, double s) {
    const double v = minimumJerk(u);
    Eigen::VectorXd p(2);
    p(0) = 0.2 * (1.0 + s) * std::sin(2.0 * std::numbers::pi * v);
    p(1) = 0.3 * v;
    return p;
  });
}

}  // namespace kitt::learner::test
