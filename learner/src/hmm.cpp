#include "kitt/learner/hmm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "kitt/core/check.hpp"

namespace kitt::learner {
namespace {

using core::ConfigError;

constexpr double kNegInf = -std::numeric_limits<double>::infinity();
// Smallest absolute covariance floor, so that constant data still gives a factorisable model.
constexpr double kMinAbsoluteFloor = 1e-12;
// Smallest time variance of a time-space Gaussian (time variables are unitless, ~1/12).
constexpr double kMinTimeVariance = 1e-6;

double logSumExp(const double* v, int n) {
  double m = kNegInf;
  for (int i = 0; i < n; ++i) m = std::max(m, v[i]);
  if (m == kNegInf) return kNegInf;
  double s = 0.0;
  for (int i = 0; i < n; ++i) s += std::exp(v[i] - m);
  return m + std::log(s);
}

std::string seqName(size_t k) { return "sequence " + std::to_string(k); }

// Weighted sufficient statistics of a Gaussian, accumulated around a fixed offset so that the
// one-pass second moment does not lose precision for data far from the origin.
struct Moments {
  double n = 0.0;
  Vector s1;
  Matrix s2;
  void reset(int dim) {
    n = 0.0;
    s1 = Vector::Zero(dim);
    s2 = Matrix::Zero(dim, dim);
  }
  void add(const Vector& y, double w) {
    n += w;
    s1 += w * y;
    s2.noalias() += w * y * y.transpose();
  }
  // mean (in the original coordinates) and covariance.
  void get(const Vector& offset, Vector& mean, Matrix& cov) const {
    const Vector m = s1 / n;
    mean = m + offset;
    cov = s2 / n - m * m.transpose();
  }
};

double weightedMeanLength(const std::vector<Sequence>& seqs) {
  double w = 0.0, n = 0.0;
  for (const auto& s : seqs) {
    if (s.weight <= 0.0) continue;
    w += s.weight;
    n += s.weight * static_cast<double>(s.x.cols());
  }
  return n / w;
}

Vector weightedMean(const std::vector<Sequence>& seqs) {
  Vector sum = Vector::Zero(seqs.front().x.rows());
  double w = 0.0;
  for (const auto& s : seqs) {
    if (s.weight <= 0.0) continue;
    sum += s.weight * s.x.rowwise().sum();
    w += s.weight * static_cast<double>(s.x.cols());
  }
  return sum / w;
}

void computeEmissions(const HmmModel& model, HmmData& data, const Matrix& x) {
  const int L = model.num_states, M = model.num_mixtures, D = model.dim;
  const auto T = x.cols();
  const int C = L * M;
  const int K = D * (D + 1) / 2;
  data.cholesky.resize(static_cast<size_t>(C));
  data.log_det.resize(C);
  if (M > 1) data.log_component.resize(C, T);
  data.log_emission.resize(L, T);
  data.emission_terms.resize(static_cast<Eigen::Index>(C) * (K + D + 1));
  const double log2pi = std::log(2.0 * std::numbers::pi);
  for (int c = 0; c < C; ++c) {
    const Gaussian& g = model.components[static_cast<size_t>(c)];
    Eigen::LLT<Matrix> llt(g.covariance);
    KITT_DEMAND(llt.info() == Eigen::Success);
    Matrix& chol = data.cholesky[static_cast<size_t>(c)];
    chol = llt.matrixL();
    data.log_det(c) = 2.0 * chol.diagonal().array().log().sum();
    const Matrix whiten = chol.triangularView<Eigen::Lower>().solve(Matrix::Identity(D, D));
    const Vector shift = whiten * g.mean;
    const double weight = model.mixture_weights(c / M, c % M);
    const double log_w = weight > 0.0 ? std::log(weight) : kNegInf;
    double* p = data.emission_terms.data() + static_cast<Eigen::Index>(c) * (K + D + 1);
    int k = 0;
    for (int a = 0; a < D; ++a) {
      for (int b = 0; b <= a; ++b) p[k++] = whiten(a, b);
    }
    for (int a = 0; a < D; ++a) p[K + a] = shift(a);
    p[K + D] = -0.5 * (static_cast<double>(D) * log2pi + data.log_det(c)) + log_w;
  }
  // log N_c(x_t) + log c_c = k_c - |z_c(t)|^2 / 2 with the whitened z_c(t) = W_c x_t - W_c mu_c,
  // W_c = L_c^-1, one component at a time over the whole sequence: with x stored per coordinate
  // (T x D), z_a = sum_b<=a W_ab x_b - (W mu)_a is a few SIMD passes over contiguous arrays
  // (measured faster than a per-sample loop unrolled for D = 3). The results go to contiguous
  // columns (T x C) first and are transposed once into the L x T layout the recursions read
  // (writing each component straight into its strided row had taken a third of the pass's time).
  data.coordinates = x.transpose();
  data.by_component.resize(T, C);
  data.whitened.resize(T);
  for (int c = 0; c < C; ++c) {
    const double* p = data.emission_terms.data() + static_cast<Eigen::Index>(c) * (K + D + 1);
    double* __restrict out = data.by_component.col(c).data();
    if (D == 3) {
      // The positions of the end effector or of a link: one fused pass per component, on raw
      // arrays (as an Eigen expression the loop reloaded every coefficient from the expression
      // object at every packet).
      const double* __restrict x0 = data.coordinates.col(0).data();
      const double* __restrict x1 = data.coordinates.col(1).data();
      const double* __restrict x2 = data.coordinates.col(2).data();
      const double w00 = p[0], w10 = p[1], w11 = p[2], w20 = p[3], w21 = p[4], w22 = p[5];
      const double m0 = p[6], m1 = p[7], m2 = p[8], k0 = p[9];
      for (Eigen::Index t = 0; t < T; ++t) {
        const double z0 = x0[t] * w00 - m0;
        const double z1 = x0[t] * w10 + x1[t] * w11 - m1;
        const double z2 = x0[t] * w20 + x1[t] * w21 + x2[t] * w22 - m2;
        out[t] = k0 - 0.5 * (z0 * z0 + z1 * z1 + z2 * z2);
      }
      continue;
    }
    auto squared = data.by_component.col(c).array();
    auto z = data.whitened.array();
    squared.setZero();
    int k = 0;
    for (int a = 0; a < D; ++a) {
      z = data.coordinates.col(0).array() * p[k++] - p[K + a];
      for (int b = 1; b <= a; ++b) z += data.coordinates.col(b).array() * p[k++];
      squared += z.square();
    }
    squared = p[K + D] - 0.5 * squared;
  }
  Matrix& per_component = M == 1 ? data.log_emission : data.log_component;
  {
    const double* __restrict in = data.by_component.data();
    double* __restrict out = per_component.data();
    for (Eigen::Index t = 0; t < T; ++t) {
      for (int c = 0; c < C; ++c) out[t * C + c] = in[static_cast<Eigen::Index>(c) * T + t];
    }
  }
  if (M == 1) return;
  for (Eigen::Index t = 0; t < T; ++t) {
    for (int i = 0; i < L; ++i) {
      double v[64];
      const int m_count = std::min(M, 64);
      for (int m = 0; m < m_count; ++m) v[m] = data.log_component(i * M + m, t);
      data.log_emission(i, t) = logSumExp(v, m_count);
    }
  }
}

// statistics (C x F) += w * responsibilities (C x T) * features^T (features F x T), for the G
// components from c on. The 3-D case (F = 10) runs with G = 2 over raw arrays: two components
// keep their 2 x 10 sums in registers for the whole sequence. Eigen's general product spent
// about a third of its time packing both operands anew for every sequence.
template <std::size_t F, std::size_t G>
void accumulateStatisticsBlock(const Matrix& responsibilities, const Matrix& features, double w,
                               Eigen::Index c, Matrix& statistics) {
  const auto C = responsibilities.rows();
  const auto T = responsibilities.cols();
  const double* __restrict gamma = responsibilities.data() + c;
  const double* __restrict x = features.data();
  double sums[G][F] = {};
  for (Eigen::Index t = 0; t < T; ++t) {
    const double* xt = x + t * static_cast<Eigen::Index>(F);
    for (std::size_t g = 0; g < G; ++g) {
      const double gt = gamma[t * C + static_cast<Eigen::Index>(g)];
      for (std::size_t f = 0; f < F; ++f) sums[g][f] += gt * xt[f];
    }
  }
  for (std::size_t g = 0; g < G; ++g) {
    for (std::size_t f = 0; f < F; ++f) {
      statistics(c + static_cast<Eigen::Index>(g), static_cast<Eigen::Index>(f)) += w * sums[g][f];
    }
  }
}

void accumulateStatistics(const Matrix& responsibilities, const Matrix& features, double w,
                          Matrix& statistics) {
  KITT_DEMAND(responsibilities.cols() == features.cols() &&
              statistics.rows() == responsibilities.rows() &&
              statistics.cols() == features.rows());
  if (features.rows() == 10) {
    const auto C = responsibilities.rows();
    Eigen::Index c = 0;
    for (; c + 1 < C; c += 2) {
      accumulateStatisticsBlock<10, 2>(responsibilities, features, w, c, statistics);
    }
    if (c < C) accumulateStatisticsBlock<10, 1>(responsibilities, features, w, c, statistics);
    return;
  }
  statistics.noalias() += w * responsibilities * features.transpose();
}

}  // namespace

void floorCovariance(Matrix& covariance, double floor) {
  const Matrix sym = 0.5 * (covariance + covariance.transpose());
  Eigen::SelfAdjointEigenSolver<Matrix> eig(sym);
  Vector values = eig.eigenvalues();
  bool changed = false;
  for (Eigen::Index k = 0; k < values.size(); ++k) {
    if (!(values(k) >= floor)) {
      values(k) = floor;
      changed = true;
    }
  }
  covariance = changed ? Matrix(eig.eigenvectors() * values.asDiagonal() *
                                eig.eigenvectors().transpose())
                       : sym;
  covariance = 0.5 * (covariance + covariance.transpose());
}

void validateSequences(const HmmConfig& config, const std::vector<Sequence>& sequences) {
  if (config.num_states < 1 || config.num_states > 1000) {
    throw ConfigError("hmm config: num_states = " + std::to_string(config.num_states) +
                      ", expected 1..1000");
  }
  if (config.num_mixtures < 1 || config.num_mixtures > 64) {
    throw ConfigError("hmm config: num_mixtures = " + std::to_string(config.num_mixtures) +
                      ", expected 1..64");
  }
  if (config.max_iterations < 1 || config.min_iterations < 0) {
    throw ConfigError("hmm config: max_iterations = " + std::to_string(config.max_iterations) +
                      ", expected >= 1");
  }
  if (!(config.tolerance >= 0.0) || !std::isfinite(config.tolerance)) {
    throw ConfigError("hmm config: tolerance must be finite and >= 0");
  }
  if (!(config.covariance_floor > 0.0) || !std::isfinite(config.covariance_floor)) {
    throw ConfigError("hmm config: covariance_floor must be finite and > 0");
  }
  if (sequences.empty()) throw ConfigError("training data: no sequences");
  const auto dim = sequences.front().x.rows();
  bool any_weight = false;
  for (size_t k = 0; k < sequences.size(); ++k) {
    const Sequence& s = sequences[k];
    if (!std::isfinite(s.weight) || s.weight < 0.0) {
      throw ConfigError(seqName(k) + ": weight " + std::to_string(s.weight) +
                        ", expected finite and >= 0");
    }
    any_weight = any_weight || s.weight > 0.0;
    if (s.x.rows() < 1) throw ConfigError(seqName(k) + ": dimension 0, expected >= 1");
    if (s.x.rows() != dim) {
      throw ConfigError(seqName(k) + ": dimension " + std::to_string(s.x.rows()) +
                        ", expected " + std::to_string(dim) + " (as sequence 0)");
    }
    if (s.x.cols() < config.num_states || s.x.cols() < 2) {
      throw ConfigError(seqName(k) + ": " + std::to_string(s.x.cols()) +
                        " samples, fewer than the " + std::to_string(config.num_states) +
                        " states (need at least max(L, 2))");
    }
    if (s.t.size() != s.x.cols()) {
      throw ConfigError(seqName(k) + ": " + std::to_string(s.t.size()) + " times for " +
                        std::to_string(s.x.cols()) + " samples");
    }
    if (!s.x.allFinite()) throw ConfigError(seqName(k) + ": non-finite sample value");
    for (Eigen::Index j = 0; j < s.t.size(); ++j) {
      if (!std::isfinite(s.t(j))) throw ConfigError(seqName(k) + ": non-finite time");
      if (j > 0 && !(s.t(j) > s.t(j - 1))) {
        throw ConfigError(seqName(k) + ": time not strictly increasing at sample " +
                          std::to_string(j));
      }
    }
  }
  if (!any_weight) throw ConfigError("training data: every sequence has weight 0");
}

double dataScale(const std::vector<Sequence>& sequences) {
  const Vector mean = weightedMean(sequences);
  double sum = 0.0, w = 0.0;
  for (const auto& s : sequences) {
    if (s.weight <= 0.0) continue;
    sum += s.weight * (s.x.colwise() - mean).squaredNorm();
    w += s.weight * static_cast<double>(s.x.cols());
  }
  return sum / w / static_cast<double>(sequences.front().x.rows());
}

HmmModel initKbins(const HmmConfig& config, const std::vector<Sequence>& sequences) {
  const int L = config.num_states, M = config.num_mixtures;
  const int D = static_cast<int>(sequences.front().x.rows());
  HmmModel model;
  model.num_states = L;
  model.num_mixtures = M;
  model.dim = D;
  model.data_scale = dataScale(sequences);
  const double floor = std::max(config.covariance_floor * model.data_scale, kMinAbsoluteFloor);
  const Vector offset = weightedMean(sequences);
  std::vector<Moments> moments(static_cast<size_t>(L * M));
  for (auto& m : moments) m.reset(D);
  for (const auto& s : sequences) {
    if (s.weight <= 0.0) continue;
    const auto T = s.x.cols();
    for (Eigen::Index t = 0; t < T; ++t) {
      // Bin of sample t: floor(t L / T); sub-bin: position inside the bin, M equal parts.
      const auto state = static_cast<int>((t * L) / T);
      const Eigen::Index begin = (static_cast<Eigen::Index>(state) * T + L - 1) / L;
      const Eigen::Index end = (static_cast<Eigen::Index>(state + 1) * T + L - 1) / L;
      const auto len = std::max<Eigen::Index>(end - begin, 1);
      const auto sub = static_cast<int>(std::min<Eigen::Index>(((t - begin) * M) / len, M - 1));
      moments[static_cast<size_t>(state * M + sub)].add(s.x.col(t) - offset, s.weight);
    }
  }
  model.components.resize(static_cast<size_t>(L * M));
  model.mixture_weights = Matrix::Zero(L, M);
  for (int i = 0; i < L; ++i) {
    double total = 0.0;
    for (int m = 0; m < M; ++m) total += moments[static_cast<size_t>(i * M + m)].n;
    for (int m = 0; m < M; ++m) {
      Moments& mo = moments[static_cast<size_t>(i * M + m)];
      Gaussian& g = model.components[static_cast<size_t>(i * M + m)];
      if (mo.n > 0.0) {
        mo.get(offset, g.mean, g.covariance);
      } else {
        // A sub-bin without samples (more mixtures than samples in a bin): the state's data.
        g.mean = offset;
        g.covariance = Matrix::Identity(D, D) * model.data_scale;
      }
      floorCovariance(g.covariance, floor);
      model.mixture_weights(i, m) = total > 0.0 ? std::max(mo.n / total, 1e-6) : 1.0 / M;
    }
    model.mixture_weights.row(i) /= model.mixture_weights.row(i).sum();
  }
  // Expected state duration T/L (pbdlib's left-right initialisation), a_ii kept >= 0.5.
  const double t_mean = weightedMeanLength(sequences);
  const double stay = std::max(1.0 - static_cast<double>(L) / t_mean, 0.5);
  model.transitions = Matrix::Zero(L, L);
  for (int i = 0; i + 1 < L; ++i) {
    model.transitions(i, i) = stay;
    model.transitions(i, i + 1) = 1.0 - stay;
  }
  model.transitions(L - 1, L - 1) = 1.0;
  model.priors = Vector::Zero(L);
  model.priors(0) = 1.0;
  model.occupancy = Vector::Constant(L, 1.0 / L);
  model.state_durations = Vector::Zero(L);
  model.local.resize(static_cast<size_t>(L));
  model.phase.resize(static_cast<size_t>(L));
  return model;
}

namespace {

// The scaled pass (algorithms note 1.2, Rabiner's scaling with other scale factors): alpha_t is
// p(o_1..t, q_t) divided by prod_u<=t max_j b_j(o_u) 2^-k_u (the k_u below), r_t(j) = b_j(o_t)
// times the same factor of t alone, and beta_t(i) = sum_j a_ij r_t+1(j) beta_t+1(j) from
// beta_T = 1 / sum_i alpha_T(i), so that sum_i alpha_t(i) beta_t(i) = 1 at every t in exact
// arithmetic. Returns false when that sum leaves 1 or a value overflows (the caller then redoes
// the sequence in the log domain). What it cannot see: a path the filter dropped below 1e-308
// that later observations need; the identity holds for the truncated model as well. Sequences
// far from the model (corrections) therefore run in the log domain from the start
// (HmmConfig::log_domain).
bool scaledForwardBackward(const Vector& priors, const Matrix& transitions, HmmData& data,
                           int num_samples, bool end_in_last_state,
                           ForwardBackwardResult& result) {
  const auto L = transitions.rows();
  const int T = num_samples;
  result.num_samples = T;
  // The band of the left-to-right transition matrix: stay_i = a_ii, next_i = a_i,i+1 (next_L = 0).
  data.band.resize(L, 2);
  for (Eigen::Index i = 0; i < L; ++i) {
    data.band(i, 0) = transitions(i, i);
    data.band(i, 1) = i + 1 < L ? transitions(i, i + 1) : 0.0;
  }
  const double* stay = data.band.col(0).data();
  const double* next = data.band.col(1).data();
  // Emissions enter as e_t(i) = b_i(o_t) / max_j b_j(o_t), one exp per reachable state whose
  // ratio is above exp(-700) (the others are truncated to 0: the backward recovers their exact
  // factor below); if that leaves no reachable state at some t (a sample far from all of them),
  // the step is redone in the log domain.
  // Scaling: alpha_t is multiplied by a power of two 2^k_t only when its sum s_t fell below 2^-64
  // (the sum is then in [0.5, 1)); between such steps the sum can only shrink (the rows of A sum
  // to 1 and e_t <= 1), so it stays in (1e-280, 1]. A power of two is exact, and the usual step
  // has no division and no exponent extraction on the serial dependence alpha_t-1 -> alpha_t,
  // which sets the pace of the pass (Rabiner's 1 / s_t at every t was its slowest link).
  auto log_emission = data.log_emission.leftCols(T);
  data.emission_max = log_emission.colwise().maxCoeff().transpose();
  data.band_scratch.resize(L, 2);
  double* e = data.band_scratch.col(0).data();
  long scale_exponent = 0;  // sum_t k_t
  for (int t = 0; t < T; ++t) {
    double* alpha = data.alpha.col(t).data();
    double* r = data.prediction.col(t).data();
    const double* alpha_prev = t > 0 ? data.alpha.col(t - 1).data() : nullptr;
    const double emission_max = data.emission_max(t);
    double s = 0.0;
    for (Eigen::Index i = 0; i < L; ++i) {
      double pred;
      if (t == 0) {
        pred = priors(i);
      } else {
        pred = alpha_prev[i] * stay[i];
        if (i > 0) pred += alpha_prev[i - 1] * next[i - 1];
      }
      // r holds the prediction until it is known whether the scaling held.
      r[i] = pred;
      // (The most likely state's ratio is exactly 1: no exp for it.)
      const double diff = log_emission(i, t) - emission_max;
      e[i] = pred > 0.0 && diff > -700.0 ? (diff == 0.0 ? 1.0 : std::exp(diff)) : 0.0;
      alpha[i] = pred * e[i];
      s += alpha[i];
    }
    // emission_max_t becomes the log-domain maximum when the scaling did not hold at t.
    bool rescued = false;
    if (!(s > 1e-280)) {
      double m = kNegInf;
      for (Eigen::Index i = 0; i < L; ++i) {
        const double la = r[i] > 0.0 ? std::log(r[i]) + log_emission(i, t) : kNegInf;
        alpha[i] = la;
        m = std::max(m, la);
      }
      if (!std::isfinite(m)) return false;
      s = 0.0;
      for (Eigen::Index i = 0; i < L; ++i) {
        alpha[i] = std::exp(alpha[i] - m);
        s += alpha[i];
      }
      data.emission_max(t) = m;
      rescued = true;
    }
    // (Rare: every few dozen samples, so frexp's call is off the usual step.)
    int k = 0;
    double factor = 1.0;
    if (rescued || s < 0x1p-64) {
      std::frexp(s, &k);
      k = -k;
      factor = std::ldexp(1.0, k);
      for (Eigen::Index i = 0; i < L; ++i) alpha[i] *= factor;
    }
    scale_exponent += k;
    // r_t(j) = alpha_t(j) / pred_t(j) = e_t(j) 2^k_t, the factor that beta_t-1 and xi_t-1 share:
    // that where the forward kept the state, one exp where it truncated it, 0 where it is
    // unreachable (pred = 0; such a state's beta only feeds unreachable states).
    for (Eigen::Index i = 0; i < L; ++i) {
      if (!(r[i] > 0.0)) {
        r[i] = 0.0;
      } else if (alpha[i] > 0.0) {
        r[i] = rescued ? alpha[i] / r[i] : e[i] * factor;
      } else {
        // b_j(o_t) exp(-emission_max_t) 2^k_t; below exp(-746) it is 0 in double precision
        // (the smallest subnormal is exp(-744.4)), so the exp is not called.
        const double exponent_r = log_emission(i, t) - data.emission_max(t) +
                                  static_cast<double>(k) * std::numbers::ln2;
        r[i] = exponent_r < -746.0 ? 0.0 : std::exp(std::min(exponent_r, 709.0));
      }
    }
  }
  // log p(O) = sum_t emission_max_t - ln 2 sum_t k_t + log of the final sum (alpha_T(L) with the
  // end constraint, p(O, q_T = L)).
  const double* alpha_end = data.alpha.col(T - 1).data();
  double end_sum = 0.0;
  if (end_in_last_state) {
    end_sum = alpha_end[L - 1];
  } else {
    for (Eigen::Index i = 0; i < L; ++i) end_sum += alpha_end[i];
  }
  if (!(end_sum > 0.0)) return false;
  const double log_likelihood = data.emission_max.head(T).sum() + std::log(end_sum) -
                                static_cast<double>(scale_exponent) * std::numbers::ln2;
  result.log_likelihood = log_likelihood;
  if (!std::isfinite(log_likelihood)) return false;
  // beta_T = 1 / end_sum (on state L only with the end constraint) makes
  // sum_i alpha_t(i) beta_t(i) = 1 at every t.
  if (end_in_last_state) {
    data.beta.col(T - 1).setZero();
    data.beta(L - 1, T - 1) = 1.0 / end_sum;
  } else {
    data.beta.col(T - 1).setConstant(1.0 / end_sum);
  }
  // Backward, posteriors and transition counts in one sweep. With u_t(j) = r_t(j) beta_t(j):
  // beta_t-1(i) = a_ii u_t(i) + a_i,i+1 u_t(i+1), xi_t-1(i, j) = alpha_t-1(i) a_ij u_t(j) / z_t-1
  // and gamma_t-1(i) = sum_j xi_t-1(i, j), where z_t-1 = sum_i alpha_t-1(i) beta_t-1(i) is 1 in
  // exact arithmetic (checked: the pass fails when it is not).
  constexpr double kNormTolerance = 1e-6;
  {
    double norm = 0.0;
    for (Eigen::Index i = 0; i < L; ++i) {
      data.gamma(i, T - 1) = data.alpha(i, T - 1) * data.beta(i, T - 1);
      norm += data.gamma(i, T - 1);
    }
    if (!(std::abs(norm - 1.0) <= kNormTolerance)) return false;
    data.gamma.col(T - 1) /= norm;
  }
  data.xi_sum = Matrix::Zero(L, 2);
  double* xi_stay = data.xi_sum.col(0).data();
  double* xi_next = data.xi_sum.col(1).data();
  double* w_stay = data.band_scratch.col(0).data();
  double* w_next = data.band_scratch.col(1).data();
  for (int t = T - 1; t > 0; --t) {
    const double* r = data.prediction.col(t).data();
    const double* beta = data.beta.col(t).data();
    const double* alpha_prev = data.alpha.col(t - 1).data();
    double* beta_prev = data.beta.col(t - 1).data();
    double* gamma_prev = data.gamma.col(t - 1).data();
    // (Two partial sums of z: one chain of dependent additions would set the pace.)
    double z_stay = 0.0, z_next = 0.0;
    double u_next = 0.0;  // u_t(i + 1), walking i downwards
    for (Eigen::Index i = L - 1; i >= 0; --i) {
      const double u = r[i] * beta[i];
      const double b_stay = stay[i] * u;
      const double b_next = next[i] * u_next;
      beta_prev[i] = b_stay + b_next;
      const double ws = alpha_prev[i] * b_stay;
      const double wn = alpha_prev[i] * b_next;
      w_stay[i] = ws;
      w_next[i] = wn;
      z_stay += ws;
      z_next += wn;
      u_next = u;
    }
    const double z = z_stay + z_next;
    if (!(std::abs(z - 1.0) <= kNormTolerance)) return false;
    const double inv_z = 1.0 / z;
    for (Eigen::Index i = 0; i < L; ++i) {
      xi_stay[i] += w_stay[i] * inv_z;
      xi_next[i] += w_next[i] * inv_z;
      gamma_prev[i] = (w_stay[i] + w_next[i]) * inv_z;
    }
  }
  return data.xi_sum.allFinite();
}

// exp(x), with 0 for x < -746 without calling exp: below -745.13 its result is 0 in double
// precision anyway, and glibc takes a slow underflow path (errno) to say so.
double expOrZero(double x) { return x < -746.0 ? 0.0 : std::exp(x); }

double logAdd(double a, double b) {
  if (a == kNegInf) return b;
  if (b == kNegInf) return a;
  return a > b ? a + std::log1p(expOrZero(b - a)) : b + std::log1p(expOrZero(a - b));
}

// The same pass on log alpha and log beta (log-sum-exps on the band): it cannot underflow, at
// about five times the cost; used with HmmConfig::log_domain or when the scaled pass fails.
// Afterwards alpha and beta hold the log variables; gamma and xi_sum are as after the scaled pass.
void logForwardBackward(const Vector& priors, const Matrix& transitions, HmmData& data,
                        int num_samples, bool end_in_last_state,
                        ForwardBackwardResult& result) {
  const auto L = transitions.rows();
  const int T = num_samples;
  data.xi_sum = Matrix::Zero(L, 2);
  result.num_samples = T;
  // log a_ii and log a_i,i+1, once per pass (a log per state-sample was a third of the time).
  data.log_band.resize(L, 2);
  for (Eigen::Index i = 0; i < L; ++i) {
    const double stay = transitions(i, i);
    const double next = i + 1 < L ? transitions(i, i + 1) : 0.0;
    data.log_band(i, 0) = stay > 0.0 ? std::log(stay) : kNegInf;
    data.log_band(i, 1) = next > 0.0 ? std::log(next) : kNegInf;
  }
  auto log_a = [&](Eigen::Index i, Eigen::Index j) { return data.log_band(i, j == i ? 0 : 1); };
  for (Eigen::Index i = 0; i < L; ++i) {
    data.alpha(i, 0) = (priors(i) > 0.0 ? std::log(priors(i)) : kNegInf) + data.log_emission(i, 0);
  }
  for (int t = 1; t < T; ++t) {
    for (Eigen::Index j = 0; j < L; ++j) {
      double v = data.alpha(j, t - 1) + log_a(j, j);
      if (j > 0) v = logAdd(v, data.alpha(j - 1, t - 1) + log_a(j - 1, j));
      data.alpha(j, t) = v + data.log_emission(j, t);
    }
  }
  double ll = kNegInf;
  if (end_in_last_state) {
    ll = data.alpha(L - 1, T - 1);
  } else {
    for (Eigen::Index i = 0; i < L; ++i) ll = logAdd(ll, data.alpha(i, T - 1));
  }
  result.log_likelihood = ll;
  if (!std::isfinite(ll)) return;
  data.beta.col(T - 1).setZero();
  if (end_in_last_state) {
    data.beta.col(T - 1).setConstant(kNegInf);
    data.beta(L - 1, T - 1) = 0.0;
  }
  for (int t = T - 2; t >= 0; --t) {
    for (Eigen::Index i = 0; i < L; ++i) {
      double v = log_a(i, i) + data.log_emission(i, t + 1) + data.beta(i, t + 1);
      if (i + 1 < L) {
        v = logAdd(v, log_a(i, i + 1) + data.log_emission(i + 1, t + 1) + data.beta(i + 1, t + 1));
      }
      data.beta(i, t) = v;
    }
  }
  for (int t = 0; t < T; ++t) {
    for (Eigen::Index i = 0; i < L; ++i) {
      data.gamma(i, t) = expOrZero(data.alpha(i, t) + data.beta(i, t) - ll);
    }
    // Exact up to rounding; normalised so that the statistics sum to the sample count.
    data.gamma.col(t) /= data.gamma.col(t).sum();
    if (t + 1 < T) {
      for (Eigen::Index i = 0; i < L; ++i) {
        const double base = data.alpha(i, t) - ll;
        data.xi_sum(i, 0) +=
            expOrZero(base + log_a(i, i) + data.log_emission(i, t + 1) + data.beta(i, t + 1));
        if (i + 1 < L) {
          data.xi_sum(i, 1) += expOrZero(base + log_a(i, i + 1) +
                                         data.log_emission(i + 1, t + 1) + data.beta(i + 1, t + 1));
        }
      }
    }
  }
}

}  // namespace

ForwardBackwardResult forwardBackwardOnEmissions(const Vector& priors, const Matrix& transitions,
                                                 HmmData& data, int num_samples,
                                                 const PassOptions& options) {
  const auto L = transitions.rows();
  data.alpha.resize(L, num_samples);
  data.prediction.resize(L, num_samples);
  data.beta.resize(L, num_samples);
  data.gamma.resize(L, num_samples);
  ForwardBackwardResult result;
  if (options.log_domain || !scaledForwardBackward(priors, transitions, data, num_samples,
                                                   options.end_in_last_state, result)) {
    result = ForwardBackwardResult{};
    logForwardBackward(priors, transitions, data, num_samples, options.end_in_last_state, result);
    if (!options.log_domain) ++data.log_domain_passes;
  }
  return result;
}

ForwardBackwardResult forwardBackward(const HmmModel& model, HmmData& data, const Matrix& x,
                                      const PassOptions& options) {
  computeEmissions(model, data, x);
  return forwardBackwardOnEmissions(model.priors, model.transitions, data,
                                    static_cast<int>(x.cols()), options);
}

double logLikelihood(const HmmModel& model, HmmData& data, const Matrix& x) {
  return forwardBackward(model, data, x).log_likelihood;
}

std::vector<int> viterbi(const HmmModel& model, HmmData& data, const Matrix& x,
                         bool end_in_last_state) {
  computeEmissions(model, data, x);
  const int L = model.num_states;
  const auto T = x.cols();
  data.delta.resize(L, T);
  data.psi.resize(L, T);
  const Matrix log_a = model.transitions.array().log().matrix();
  for (int i = 0; i < L; ++i) {
    data.delta(i, 0) =
        (model.priors(i) > 0.0 ? std::log(model.priors(i)) : kNegInf) + data.log_emission(i, 0);
    data.psi(i, 0) = i;
  }
  for (Eigen::Index t = 1; t < T; ++t) {
    for (int j = 0; j < L; ++j) {
      double best = kNegInf;
      int arg = j;
      for (int i = std::max(0, j - 1); i <= j; ++i) {
        if (model.transitions(i, j) <= 0.0) continue;
        const double v = data.delta(i, t - 1) + log_a(i, j);
        // Ties go to the earlier state (i < j is visited first only if strictly better).
        if (v > best) {
          best = v;
          arg = i;
        }
      }
      data.delta(j, t) = best + data.log_emission(j, t);
      data.psi(j, t) = arg;
    }
  }
  std::vector<int> path(static_cast<size_t>(T));
  int state = end_in_last_state ? L - 1 : 0;
  double best = kNegInf;
  for (int i = 0; i < L && !end_in_last_state; ++i) {
    if (data.delta(i, T - 1) > best) {
      best = data.delta(i, T - 1);
      state = i;
    }
  }
  for (Eigen::Index t = T - 1; t >= 0; --t) {
    path[static_cast<size_t>(t)] = state;
    state = data.psi(state, t);
  }
  return path;
}

HmmModel baumWelch(const HmmConfig& config, const HmmModel& initial,
                   const std::vector<Sequence>& sequences, HmmData& data,
                   const BaumWelchOptions& options) {
  validateSequences(config, sequences);
  if (initial.num_states != config.num_states || initial.num_mixtures != config.num_mixtures ||
      initial.dim != static_cast<int>(sequences.front().x.rows())) {
    throw ConfigError("baumWelch: initial model has L = " + std::to_string(initial.num_states) +
                      ", M = " + std::to_string(initial.num_mixtures) +
                      ", D = " + std::to_string(initial.dim) + "; data/config want L = " +
                      std::to_string(config.num_states) + ", M = " +
                      std::to_string(config.num_mixtures) +
                      ", D = " + std::to_string(sequences.front().x.rows()));
  }
  const int L = initial.num_states, M = initial.num_mixtures, D = initial.dim;
  const int C = L * M;
  const double floor =
      options.floor > 0.0
          ? options.floor
          : std::max(config.covariance_floor * initial.data_scale, kMinAbsoluteFloor);
  const bool any_frozen =
      std::find(options.frozen.begin(), options.frozen.end(), true) != options.frozen.end();
  auto frozen = [&](int i) {
    return any_frozen && static_cast<size_t>(i) < options.frozen.size() &&
           options.frozen[static_cast<size_t>(i)];
  };
  double total_weight = 0.0;
  for (const auto& s : sequences) total_weight += s.weight * static_cast<double>(s.x.cols());
  const Vector offset = weightedMean(sequences);

  HmmModel model = initial;
  // Per sequence the features whose responsibility-weighted sums are the sufficient statistics,
  // which do not change across iterations: a row of ones (counts), the data relative to the
  // offset y (first moments) and the products y_a y_b, a <= b (packed second moments).
  const int K = D * (D + 1) / 2;
  const int F = 1 + D + K;
  std::vector<Matrix> features(sequences.size());
  for (size_t k = 0; k < sequences.size(); ++k) {
    if (sequences[k].weight <= 0.0) continue;
    Matrix& f = features[k];
    f.resize(F, sequences[k].x.cols());
    f.row(0).setOnes();
    f.middleRows(1, D) = sequences[k].x.colwise() - offset;
    int row = 1 + D;
    for (int a = 0; a < D; ++a) {
      for (int b = a; b < D; ++b) {
        f.row(row++) = f.row(1 + a).cwiseProduct(f.row(1 + b));
      }
    }
  }
  std::vector<Moments> moments(static_cast<size_t>(C));
  Matrix statistics_acc(C, F);
  Matrix xi_acc(L, 2), gamma_acc(L, 1);
  double previous = kNegInf;
  HmmModel previous_model = model;
  for (int iteration = 0;; ++iteration) {
    // E-step over every sequence of positive weight.
    statistics_acc.setZero();
    xi_acc.setZero();
    gamma_acc.setZero();
    Vector prior_acc = Vector::Zero(L);
    double ll = 0.0;
    for (size_t k = 0; k < sequences.size(); ++k) {
      const Sequence& s = sequences[k];
      if (s.weight <= 0.0) continue;
      const ForwardBackwardResult fb = forwardBackward(model, data, s.x, passOptions(config));
      if (!std::isfinite(fb.log_likelihood)) {
        // Gaussian emissions make every sequence possible under any valid model; only a model
        // with non-finite parameters gets here. From the initial model that is the caller's
        // error; after an M-step, EM stops at the last model that explains every sequence.
        if (iteration == 0) {
          throw ConfigError("baumWelch: training sequence " + std::to_string(k) +
                            " has zero likelihood under the initial model");
        }
        ll = kNegInf;
        break;
      }
      ll += s.weight * fb.log_likelihood;
      const auto T = s.x.cols();
      xi_acc += s.weight * data.xi_sum;
      // (sum_t<T gamma_t comes with the statistics below: only the last sample is taken off.)
      gamma_acc -= s.weight * data.gamma.col(T - 1);
      prior_acc += s.weight * data.gamma.col(0);
      const Matrix* responsibilities = &data.gamma;
      if (M > 1) {
        data.scratch.resize(C, T);
        // gamma_t(i, m) = gamma_t(i) c_im N_im(o_t) / b_i(o_t).
        for (int c = 0; c < C; ++c) {
          const int i = c / M;
          data.scratch.row(c) =
              (data.gamma.row(i).array() *
               (data.log_component.row(c) - data.log_emission.row(i)).array().exp())
                  .matrix();
        }
        responsibilities = &data.scratch;
      }
      // Sufficient statistics of all components at once: one product of the features with the
      // responsibilities.
      accumulateStatistics(*responsibilities, features[k], s.weight, statistics_acc);
    }
    for (int c = 0; c < C; ++c) gamma_acc(c / M, 0) += statistics_acc(c, 0);
    // Exact EM cannot lower the likelihood; rounding can, by a few ulps of the total. A step
    // that lowers it by more is not taken: EM stops at the previous model.
    if (iteration > 0 && !(ll >= previous - 1e-9 * std::abs(previous))) {
      model = previous_model;
      break;
    }
    if (options.history != nullptr) options.history->push_back(ll);
    model.log_likelihood = ll;
    model.iterations = iteration;
    const bool converged = iteration >= config.min_iterations &&
                           (ll - previous) < config.tolerance * total_weight;
    if (converged || iteration >= config.max_iterations) break;
    previous = ll;
    previous_model = model;
    for (int c = 0; c < C; ++c) {
      Moments& mo = moments[static_cast<size_t>(c)];
      mo.n = statistics_acc(c, 0);
      mo.s1 = statistics_acc.row(c).segment(1, D).transpose();
      mo.s2.resize(D, D);
      int row = 0;
      for (int a = 0; a < D; ++a) {
        for (int b = a; b < D; ++b) {
          mo.s2(a, b) = mo.s2(b, a) = statistics_acc(c, 1 + D + row++);
        }
      }
    }
    // M-step (weighted multi-sequence re-estimation, algorithms note 1.3). pi stays e_1 under
    // the left-to-right topology (gamma_1 = e_1), so it is re-estimated by the same formula.
    model.priors = prior_acc / prior_acc.sum();
    for (int i = 0; i < L; ++i) {
      if (frozen(i)) continue;
      if (i + 1 < L && gamma_acc(i, 0) > 0.0) {
        const double stay = xi_acc(i, 0) / gamma_acc(i, 0);
        const double next = xi_acc(i, 1) / gamma_acc(i, 0);
        const double norm = stay + next;
        if (norm > 0.0) {
          model.transitions(i, i) = stay / norm;
          model.transitions(i, i + 1) = next / norm;
        }
      }
      double state_n = 0.0;
      for (int m = 0; m < M; ++m) state_n += moments[static_cast<size_t>(i * M + m)].n;
      for (int m = 0; m < M; ++m) {
        const int c = i * M + m;
        const Moments& mo = moments[static_cast<size_t>(c)];
        // A component with (almost) no responsibility keeps its parameters.
        if (!(mo.n > 1e-9 * total_weight)) continue;
        Gaussian& g = model.components[static_cast<size_t>(c)];
        mo.get(offset, g.mean, g.covariance);
        floorCovariance(g.covariance, floor);
        if (M > 1) model.mixture_weights(i, m) = mo.n / state_n;
      }
      if (M > 1) model.mixture_weights.row(i) /= model.mixture_weights.row(i).sum();
    }
  }
  return model;
}

void computeTimeSpace(HmmModel& model, const std::vector<Sequence>& sequences, HmmData& data,
                      double floor, const PassOptions& options) {
  const int L = model.num_states, D = model.dim;
  const Vector offset = weightedMean(sequences);
  // Joint moments of [s; x - offset] per state for s = tau (local) and s = phi (global).
  std::vector<Moments> local(static_cast<size_t>(L)), phase(static_cast<size_t>(L)),
      soft_local(static_cast<size_t>(L)), soft_phase(static_cast<size_t>(L));
  for (int i = 0; i < L; ++i) {
    local[static_cast<size_t>(i)].reset(D + 1);
    phase[static_cast<size_t>(i)].reset(D + 1);
    soft_local[static_cast<size_t>(i)].reset(D + 1);
    soft_phase[static_cast<size_t>(i)].reset(D + 1);
  }
  Vector count = Vector::Zero(L), raw_count = Vector::Zero(L);
  Vector duration_sum = Vector::Zero(L), duration_w = Vector::Zero(L);
  Vector end_sum = Vector::Zero(D);
  double w_total = 0.0, samples_total = 0.0, duration = 0.0, period = 0.0;
  Vector z(D + 1);
  for (const auto& s : sequences) {
    if (s.weight <= 0.0) continue;
    const auto T = s.x.cols();
    const double span = s.t(T - 1) - s.t(0);
    w_total += s.weight;
    end_sum += s.weight * s.x.col(T - 1);
    samples_total += s.weight * static_cast<double>(T);
    duration += s.weight * span;
    period += s.weight * span / static_cast<double>(T - 1);
    const std::vector<int> path = viterbi(model, data, s.x, options.end_in_last_state);
    forwardBackward(model, data, s.x, options);
    Eigen::Index start = 0;
    for (Eigen::Index t = 0; t <= T; ++t) {
      if (t < T && path[static_cast<size_t>(t)] == path[static_cast<size_t>(start)]) continue;
      // Segment [start, t) of state i: local phase tau runs 0 -> 1 over it.
      const int i = path[static_cast<size_t>(start)];
      const Eigen::Index n = t - start;
      for (Eigen::Index j = start; j < t; ++j) {
        const double tau = n > 1 ? static_cast<double>(j - start) / static_cast<double>(n - 1)
                                 : 0.5;
        z(0) = tau;
        z.tail(D) = s.x.col(j) - offset;
        local[static_cast<size_t>(i)].add(z, s.weight);
        z(0) = (s.t(j) - s.t(0)) / span;
        phase[static_cast<size_t>(i)].add(z, s.weight);
      }
      count(i) += s.weight * static_cast<double>(n);
      raw_count(i) += static_cast<double>(n);
      // A segment's duration counts its n sample periods.
      duration_sum(i) += s.weight * static_cast<double>(n) * span / static_cast<double>(T - 1);
      duration_w(i) += s.weight;
      start = t;
    }
    for (Eigen::Index j = 0; j < T; ++j) {
      z.tail(D) = s.x.col(j) - offset;
      for (int i = 0; i < L; ++i) {
        const double g = data.gamma(i, j);
        if (g <= 0.0) continue;
        z(0) = 0.5;
        soft_local[static_cast<size_t>(i)].add(z, s.weight * g);
        z(0) = (s.t(j) - s.t(0)) / span;
        soft_phase[static_cast<size_t>(i)].add(z, s.weight * g);
      }
    }
  }
  model.duration = duration / w_total;
  model.sample_period = period / w_total;
  model.end_mean = end_sum / w_total;
  model.local.resize(static_cast<size_t>(L));
  model.phase.resize(static_cast<size_t>(L));
  model.occupancy = count / samples_total;
  model.state_durations = Vector::Zero(L);
  auto assign = [&](const Moments& mo, TimeSpaceGaussian& out, bool uniform_time) {
    Vector mean;
    Matrix cov;
    Vector off = Vector::Zero(D + 1);
    off.tail(D) = offset;
    mo.get(off, mean, cov);
    out.time_mean = mean(0);
    out.time_variance = std::max(cov(0, 0), kMinTimeVariance);
    if (uniform_time) {
      // Soft statistics carry no local phase: treat tau as uniform on [0, 1], uncorrelated.
      out.time_mean = 0.5;
      out.time_variance = 1.0 / 12.0;
      cov.row(0).setZero();
      cov.col(0).setZero();
    }
    out.mean = mean.tail(D);
    out.time_covariance = cov.col(0).tail(D);
    out.covariance = cov.bottomRightCorner(D, D);
    floorCovariance(out.covariance, floor);
  };
  const double soft_min = 1e-9 * samples_total;
  for (int i = 0; i < L; ++i) {
    const auto k = static_cast<size_t>(i);
    // Fewer than two Viterbi samples give no covariance: use gamma-weighted data; a state
    // without any responsibility keeps the terms it had (or, after k-bins, its emission).
    if (raw_count(i) >= 2.0) {
      assign(local[k], model.local[k], false);
      assign(phase[k], model.phase[k], false);
      model.state_durations(i) = duration_sum(i) / duration_w(i);
    } else if (soft_local[k].n > soft_min) {
      assign(soft_local[k], model.local[k], true);
      assign(soft_phase[k], model.phase[k], false);
      model.state_durations(i) = soft_local[k].n / w_total * model.sample_period;
      model.occupancy(i) = soft_local[k].n / samples_total;
    } else {
      for (auto* g : {&model.local[k], &model.phase[k]}) {
        if (g->mean.size() == D) continue;
        const Gaussian& e = model.components[static_cast<size_t>(model.component(i, 0))];
        g->mean = e.mean;
        g->covariance = e.covariance;
        g->time_covariance = Vector::Zero(D);
        g->time_mean = g == &model.phase[k] ? (i + 0.5) / L : 0.5;
        g->time_variance = g == &model.phase[k] ? 1.0 / (12.0 * L * L) : 1.0 / 12.0;
      }
      model.state_durations(i) = 0.0;
      model.occupancy(i) = 0.0;
    }
  }
  model.occupancy /= model.occupancy.sum();
}

HmmModel fit(const HmmConfig& config, const std::vector<Sequence>& sequences,
             std::vector<double>* history) {
  validateSequences(config, sequences);
  HmmData data;
  const HmmModel init = initKbins(config, sequences);
  BaumWelchOptions options;
  options.history = history;
  HmmModel model = baumWelch(config, init, sequences, data, options);
  computeTimeSpace(model, sequences, data,
                   std::max(config.covariance_floor * model.data_scale, kMinAbsoluteFloor),
                   passOptions(config));
  return model;
}

std::string checkModel(const HmmModel& model) {
  std::ostringstream err;
  const int L = model.num_states, M = model.num_mixtures, D = model.dim;
  if (L < 1 || M < 1 || D < 1) return "num_states, num_mixtures and dim must be >= 1";
  if (model.priors.size() != L) return "priors: size " + std::to_string(model.priors.size());
  if (model.transitions.rows() != L || model.transitions.cols() != L) return "transitions: size";
  if (model.mixture_weights.rows() != L || model.mixture_weights.cols() != M) {
    return "mixture_weights: size";
  }
  if (model.components.size() != static_cast<size_t>(L * M)) return "components: count";
  if (model.local.size() != static_cast<size_t>(L) ||
      model.phase.size() != static_cast<size_t>(L)) {
    return "time-space terms: count";
  }
  if (model.occupancy.size() != L || model.state_durations.size() != L) {
    return "occupancy/state_durations: size";
  }
  if (!model.priors.allFinite() || !model.transitions.allFinite() ||
      !model.mixture_weights.allFinite()) {
    return "non-finite priors, transitions or mixture weights";
  }
  if (std::abs(model.priors.sum() - 1.0) > 1e-6) return "priors do not sum to 1";
  for (int i = 0; i < L; ++i) {
    if (std::abs(model.transitions.row(i).sum() - 1.0) > 1e-6) {
      return "transitions row " + std::to_string(i) + " does not sum to 1";
    }
    for (int j = 0; j < L; ++j) {
      if (model.transitions(i, j) < 0.0) return "negative transition";
      if ((j < i || j > i + 1) && model.transitions(i, j) != 0.0) {
        return "transition " + std::to_string(i) + "->" + std::to_string(j) +
               " breaks the left-to-right topology";
      }
    }
    if (std::abs(model.mixture_weights.row(i).sum() - 1.0) > 1e-6) {
      return "mixture weights of state " + std::to_string(i) + " do not sum to 1";
    }
  }
  for (size_t c = 0; c < model.components.size(); ++c) {
    const Gaussian& g = model.components[c];
    if (g.mean.size() != D || g.covariance.rows() != D || g.covariance.cols() != D) {
      return "component " + std::to_string(c) + ": size";
    }
    if (!g.mean.allFinite() || !g.covariance.allFinite()) {
      return "component " + std::to_string(c) + ": non-finite";
    }
    Eigen::LLT<Matrix> llt(g.covariance);
    if (llt.info() != Eigen::Success) {
      return "component " + std::to_string(c) + ": covariance not positive definite";
    }
  }
  for (const auto* terms : {&model.local, &model.phase}) {
    for (size_t i = 0; i < terms->size(); ++i) {
      const TimeSpaceGaussian& g = (*terms)[i];
      if (g.mean.size() != D || g.time_covariance.size() != D || g.covariance.rows() != D ||
          g.covariance.cols() != D) {
        return "time-space term " + std::to_string(i) + ": size";
      }
      if (!std::isfinite(g.time_mean) || !(g.time_variance > 0.0) || !g.mean.allFinite() ||
          !g.time_covariance.allFinite() || !g.covariance.allFinite()) {
        return "time-space term " + std::to_string(i) + ": non-finite or non-positive variance";
      }
    }
  }
  if (!model.occupancy.allFinite() || !model.state_durations.allFinite()) {
    return "non-finite occupancy or durations";
  }
  if (model.end_mean.size() != 0 &&
      (model.end_mean.size() != D || !model.end_mean.allFinite())) {
    return "end_mean: expected " + std::to_string(D) + " finite values or none";
  }
  if (!(model.duration > 0.0) || !(model.sample_period > 0.0) || !(model.data_scale >= 0.0) ||
      !std::isfinite(model.duration) || !std::isfinite(model.sample_period)) {
    return "duration, sample_period must be > 0 and data_scale >= 0";
  }
  return err.str();
}

}  // namespace kitt::learner
