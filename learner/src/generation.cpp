#include "kitt/learner/generation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "kitt/core/check.hpp"

namespace kitt::learner {
namespace {

using core::ConfigError;

constexpr int kMaxSamples = 10'000'000;
// Softened boundaries: std of the Gaussian CDF as a fraction of the mean state duration.
constexpr double kSoftBoundaryFraction = 0.1;

double normalCdf(double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); }

double logNormal(double x, double mean, double variance) {
  const double d = x - mean;
  return -0.5 * (std::log(2.0 * std::numbers::pi * variance) + d * d / variance);
}

// x_i(s) = mu_x,i + Sigma_x s,i (s - mu_s,i) / sigma_ss,i (conditioning, algorithms note 1.5).
void conditional(const TimeSpaceGaussian& g, double s, Eigen::Ref<Vector> out) {
  out = g.mean + g.time_covariance * ((s - g.time_mean) / g.time_variance);
}

// Expected durations of the deterministic state sequence in model samples: d_i = 1/(1 - a_ii);
// the absorbing last state (a_LL = 1) takes its Viterbi duration.
Vector expectedDurations(const HmmModel& model) {
  const int L = model.num_states;
  Vector d(L);
  for (int i = 0; i < L; ++i) {
    const double viterbi = model.state_durations(i) / model.sample_period;
    const double stay = model.transitions(i, i);
    d(i) = (i + 1 < L && stay < 1.0) ? 1.0 / (1.0 - stay) : std::max(viterbi, 1.0);
  }
  return d;
}

// State boundaries of the deterministic sequence q(1) = argmax pi (state 0), stay d_i, next
// argmax_j!=i a_ij (state i+1), scaled so that the segments fill n samples.
std::vector<int> boundaries(const Vector& durations, int n) {
  const auto L = durations.size();
  std::vector<int> b(static_cast<size_t>(L + 1));
  const double total = durations.sum();
  double acc = 0.0;
  b[0] = 0;
  for (Eigen::Index i = 0; i < L; ++i) {
    acc += durations(i);
    b[static_cast<size_t>(i + 1)] = static_cast<int>(std::lround(acc / total * n));
  }
  b[static_cast<size_t>(L)] = n;
  return b;
}

double localTau(const std::vector<int>& b, int i, double k) {
  const int len = b[static_cast<size_t>(i + 1)] - b[static_cast<size_t>(i)];
  if (len <= 1) return 0.5;
  return (k - b[static_cast<size_t>(i)]) / static_cast<double>(len - 1);
}

// Left-to-right transitions whose expected stay matches d (samples).
Matrix transitionsFor(const Vector& d) {
  const auto L = d.size();
  Matrix a = Matrix::Zero(L, L);
  for (Eigen::Index i = 0; i + 1 < L; ++i) {
    const double leave = 1.0 / std::max(d(i), 1.0);
    a(i, i) = 1.0 - leave;
    a(i, i + 1) = leave;
  }
  a(L - 1, L - 1) = 1.0;
  return a;
}

}  // namespace

std::string_view methodName(GenerationMethod method) {
  switch (method) {
    case GenerationMethod::kPaper: return "paper";
    case GenerationMethod::kHard: return "hard";
    case GenerationMethod::kSoft: return "soft";
    case GenerationMethod::kPhaseForwardBackward: return "phase-fb";
    case GenerationMethod::kPhaseGmr: return "phase-gmr";
  }
  return "unknown";
}

std::optional<GenerationMethod> methodFromName(std::string_view name) {
  for (GenerationMethod m : allMethods()) {
    if (methodName(m) == name) return m;
  }
  return std::nullopt;
}

std::vector<GenerationMethod> allMethods() {
  return {GenerationMethod::kPaper, GenerationMethod::kHard, GenerationMethod::kSoft,
          GenerationMethod::kPhaseForwardBackward, GenerationMethod::kPhaseGmr};
}

namespace {

// Every method evaluates the states' regressions x_i(s) = mu_x + Sigma_xs / sigma_s (s - mu_s),
// and the last state of a point-to-point motion holds both the final descent and the rest: its
// line, evaluated at the end, overshoots the rest position (a descent over a fifth of the
// segment puts the end 16 % of the descent height below the rest). The end is therefore moved
// to the model's end point, by a quintic blend over the last state's share of the time (at
// least 10 %), which adds no velocity or acceleration at either end of the blend.
void anchorEnd(const HmmModel& model, Trajectory& out) {
  if (model.end_mean.size() != model.dim) return;
  const auto n = out.position.cols();
  const Vector shift = model.end_mean - out.position.col(n - 1);
  const double span = std::clamp(model.occupancy(model.num_states - 1), 0.1, 1.0);
  const double t_end = out.t(n - 1);
  for (Eigen::Index k = 0; k < n; ++k) {
    const double u = std::clamp((out.t(k) / t_end - (1.0 - span)) / span, 0.0, 1.0);
    out.position.col(k) += u * u * u * (10.0 - 15.0 * u + 6.0 * u * u) * shift;
  }
}

}  // namespace

Matrix phaseResponsibilities(const HmmModel& model, GenerationMethod method, const Vector& t) {
  KITT_DEMAND(method == GenerationMethod::kPhaseGmr ||
              method == GenerationMethod::kPhaseForwardBackward);
  KITT_DEMAND(t.size() >= 2);
  const int L = model.num_states;
  const int n = static_cast<int>(t.size());
  const double t_end = t(n - 1);
  Matrix h = Matrix::Zero(L, n);
  HmmData data;
  if (method == GenerationMethod::kPhaseGmr) {
    for (int k = 0; k < n; ++k) {
      const double phi = t(k) / t_end;
      double m = -std::numeric_limits<double>::infinity();
      for (int i = 0; i < L; ++i) {
        const TimeSpaceGaussian& g = model.phase[static_cast<size_t>(i)];
        const double occ = model.occupancy(i);
        h(i, k) = occ > 0.0 ? std::log(occ) + logNormal(phi, g.time_mean, g.time_variance)
                            : -std::numeric_limits<double>::infinity();
        m = std::max(m, h(i, k));
      }
      h.col(k) = (h.col(k).array() - m).exp().matrix();
      h.col(k) /= h.col(k).sum();
    }
  } else {
    Vector d = model.occupancy * static_cast<double>(n);
    const Matrix a = transitionsFor(d);
    data.log_emission.resize(L, n);
    for (int k = 0; k < n; ++k) {
      const double phi = t(k) / t_end;
      for (int i = 0; i < L; ++i) {
        const TimeSpaceGaussian& g = model.phase[static_cast<size_t>(i)];
        data.log_emission(i, k) = logNormal(phi, g.time_mean, g.time_variance);
      }
    }
    Vector priors = Vector::Zero(L);
    priors(0) = 1.0;
    forwardBackwardOnEmissions(priors, a, data, n);
    h = data.gamma;
  }
  return h;
}

Trajectory generate(const HmmModel& model, const GenerationRequest& request) {
  const std::string problem = checkModel(model);
  if (!problem.empty()) throw ConfigError("generate: invalid model: " + problem);
  const double duration = request.duration > 0.0 ? request.duration : model.duration;
  if (!std::isfinite(duration) || !(duration > 0.0)) {
    throw ConfigError("generate: duration " + std::to_string(duration) + " s, expected > 0");
  }
  int n = 0;
  double dt = 0.0;
  if (request.num_samples > 1) {
    n = request.num_samples;
    dt = duration / (n - 1);
  } else {
    if (!std::isfinite(request.sample_period) || !(request.sample_period > 0.0)) {
      throw ConfigError("generate: sample_period " + std::to_string(request.sample_period) +
                        " s, expected > 0");
    }
    dt = request.sample_period;
    const double count = std::round(duration / dt) + 1.0;
    if (count > kMaxSamples) {
      throw ConfigError("generate: " + std::to_string(count) + " samples, limit " +
                        std::to_string(kMaxSamples));
    }
    n = std::max(2, static_cast<int>(count));
  }
  if (n > kMaxSamples) {
    throw ConfigError("generate: num_samples " + std::to_string(n) + ", limit " +
                      std::to_string(kMaxSamples));
  }
  const int L = model.num_states, D = model.dim;
  Trajectory out;
  out.sample_period = dt;
  out.t.resize(n);
  for (int k = 0; k < n; ++k) out.t(k) = k * dt;
  const double t_end = out.t(n - 1);
  out.position = Matrix::Zero(D, n);
  Matrix h = Matrix::Zero(L, n);
  Vector xi(D);
  HmmData data;

  switch (request.method) {
    case GenerationMethod::kPaper:
    case GenerationMethod::kHard:
    case GenerationMethod::kSoft: {
      const std::vector<int> b = boundaries(expectedDurations(model), n);
      std::vector<int> state(static_cast<size_t>(n));
      std::vector<double> tau(static_cast<size_t>(n));
      for (int i = 0; i < L; ++i) {
        for (int k = b[static_cast<size_t>(i)]; k < b[static_cast<size_t>(i + 1)]; ++k) {
          state[static_cast<size_t>(k)] = i;
          tau[static_cast<size_t>(k)] = localTau(b, i, k);
        }
      }
      if (request.method == GenerationMethod::kHard) {
        for (int k = 0; k < n; ++k) h(state[static_cast<size_t>(k)], k) = 1.0;
        for (int k = 0; k < n; ++k) {
          const int i = state[static_cast<size_t>(k)];
          conditional(model.local[static_cast<size_t>(i)], tau[static_cast<size_t>(k)], xi);
          out.position.col(k) = xi;
        }
      } else if (request.method == GenerationMethod::kPaper) {
        // Forward/backward on the temporal sequence tau(t): emissions N(tau; mu_tau, sigma_tau)
        // and transitions whose expected stays are the (scaled) durations.
        Vector d(L);
        for (int i = 0; i < L; ++i) {
          d(i) = std::max(1.0, static_cast<double>(b[static_cast<size_t>(i + 1)] -
                                                   b[static_cast<size_t>(i)]));
        }
        const Matrix a = transitionsFor(d);
        data.log_emission.resize(L, n);
        for (int k = 0; k < n; ++k) {
          for (int i = 0; i < L; ++i) {
            const TimeSpaceGaussian& g = model.local[static_cast<size_t>(i)];
            data.log_emission(i, k) =
                logNormal(tau[static_cast<size_t>(k)], g.time_mean, g.time_variance);
          }
        }
        Vector priors = Vector::Zero(L);
        priors(0) = 1.0;
        forwardBackwardOnEmissions(priors, a, data, n);
        h = data.gamma;
        for (int k = 0; k < n; ++k) {
          for (int i = 0; i < L; ++i) {
            conditional(model.local[static_cast<size_t>(i)], tau[static_cast<size_t>(k)], xi);
            out.position.col(k) += h(i, k) * xi;
          }
        }
      } else {
        // Softened boundaries: h_i(k) = Phi((k - b_i) / s) - Phi((k - b_i+1) / s); the
        // differences telescope, so sum_i h_i = 1 exactly.
        const double sigma = kSoftBoundaryFraction * static_cast<double>(n) / L;
        for (int k = 0; k < n; ++k) {
          const double kk = k + 0.5;
          for (int i = 0; i < L; ++i) {
            const double lower =
                i == 0 ? 1.0 : normalCdf((kk - b[static_cast<size_t>(i)]) / sigma);
            const double upper =
                i + 1 == L ? 0.0 : normalCdf((kk - b[static_cast<size_t>(i + 1)]) / sigma);
            h(i, k) = lower - upper;
            if (h(i, k) < 1e-12) continue;
            const double s = std::clamp(localTau(b, i, k), -1.0, 2.0);
            conditional(model.local[static_cast<size_t>(i)], s, xi);
            out.position.col(k) += h(i, k) * xi;
          }
          out.position.col(k) /= h.col(k).sum();
        }
      }
      break;
    }
    case GenerationMethod::kPhaseForwardBackward:
    case GenerationMethod::kPhaseGmr: {
      h = phaseResponsibilities(model, request.method, out.t);
      for (int k = 0; k < n; ++k) {
        const double phi = out.t(k) / t_end;
        for (int i = 0; i < L; ++i) {
          if (h(i, k) < 1e-300) continue;
          conditional(model.phase[static_cast<size_t>(i)], phi, xi);
          out.position.col(k) += h(i, k) * xi;
        }
      }
      break;
    }
  }

  anchorEnd(model, out);
  out.velocity.resize(D, n);
  out.velocity.col(0) = (out.position.col(1) - out.position.col(0)) / dt;
  out.velocity.col(n - 1) = (out.position.col(n - 1) - out.position.col(n - 2)) / dt;
  for (int k = 1; k + 1 < n; ++k) {
    out.velocity.col(k) = (out.position.col(k + 1) - out.position.col(k - 1)) / (2.0 * dt);
  }
  KITT_DEMAND(out.position.allFinite());
  return out;
}

Vector interpolate(const Vector& t, const Matrix& x, double q) {
  const auto n = t.size();
  if (q <= t(0)) return x.col(0);
  if (q >= t(n - 1)) return x.col(n - 1);
  const auto* it = std::upper_bound(t.data(), t.data() + n, q);
  const auto j = static_cast<Eigen::Index>(it - t.data());
  const double a = (q - t(j - 1)) / (t(j) - t(j - 1));
  return (1.0 - a) * x.col(j - 1) + a * x.col(j);
}

ReproductionError measureReproduction(const Trajectory& trajectory,
                                      const std::vector<Sequence>& demonstrations, int num_grid) {
  KITT_DEMAND(!demonstrations.empty() && num_grid >= 2);
  const auto D = trajectory.position.rows();
  const double gen_end = trajectory.t(trajectory.t.size() - 1);
  auto meanAt = [&](double u) {
    Vector m = Vector::Zero(D);
    for (const auto& s : demonstrations) {
      const double t0 = s.t(0), t1 = s.t(s.t.size() - 1);
      m += interpolate(s.t, s.x, t0 + u * (t1 - t0));
    }
    return Vector(m / static_cast<double>(demonstrations.size()));
  };
  ReproductionError e;
  double sum = 0.0;
  for (int g = 0; g < num_grid; ++g) {
    const double u = static_cast<double>(g) / (num_grid - 1);
    const Vector diff = interpolate(trajectory.t, trajectory.position, u * gen_end) - meanAt(u);
    sum += diff.squaredNorm();
    if (g == num_grid - 1) e.end_error = diff.norm();
  }
  e.rmse = std::sqrt(sum / num_grid);
  const auto n = trajectory.position.cols();
  Vector previous = meanAt(0.0);
  for (Eigen::Index k = 1; k < n; ++k) {
    e.max_step =
        std::max(e.max_step, (trajectory.position.col(k) - trajectory.position.col(k - 1)).norm());
    const Vector current = meanAt(static_cast<double>(k) / static_cast<double>(n - 1));
    e.mean_demo_max_step = std::max(e.mean_demo_max_step, (current - previous).norm());
    previous = current;
  }
  return e;
}

}  // namespace kitt::learner
