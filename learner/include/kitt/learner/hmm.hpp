#pragma once
/// @file
/// Left-to-right hidden Markov model with Gaussian-mixture emissions (full covariances, any
/// observation dimension D), trained by Baum-Welch with scaling over several weighted sequences.
///
/// Model/Data split: HmmModel holds the parameters and is not changed by any function that takes
/// it by const reference; HmmData holds the forward/backward buffers and the factorised
/// covariances, reused across calls.
///
/// Topology: a_ij = 0 unless j == i or j == i + 1, pi = e_1, a_LL = 1. Baum-Welch keeps these
/// structural zeros (xi_t(i,j) is proportional to a_ij), and the implementation only ever touches
/// the band.
///
/// Not real-time: every function here may allocate. RT-safe: no.

#include <Eigen/Dense>

#include <string>
#include <vector>

namespace kitt::learner {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;

/// Training parameters. Every field is validated by fit()/baumWelch() (ConfigError names it).
struct HmmConfig {
  /// L, number of states (>= 1).
  int num_states = 7;
  /// M, Gaussians per state (>= 1).
  int num_mixtures = 1;
  /// EM stops after max_iterations, or when the log-likelihood gain of an iteration divided by
  /// the total weighted number of samples is below tolerance (but not before min_iterations).
  int max_iterations = 100;
  int min_iterations = 3;
  double tolerance = 1e-4;
  /// Covariance floor relative to the data scale: every covariance's eigenvalues are kept
  /// >= covariance_floor * data_scale, data_scale = mean per-dimension variance of the training
  /// data (unit^2). Eigenvalue clipping is the exact maximiser of the Gaussian likelihood under
  /// that constraint, so EM stays monotone.
  double covariance_floor = 1e-3;
  /// Run every forward-backward pass in the log domain (exact for any sequence, about 5x the
  /// cost). Off: the scaled pass, which falls back to the log domain only where its check
  /// (sum_i alpha_t(i) beta_t(i) = 1) fails. The scaled forward cannot recover a path it
  /// dropped below 1e-308 that later observations need; a corrected execution that dwells far
  /// from the model is such a sequence, so refinement turns this on.
  bool log_domain = false;
  /// Every sequence ends in the last state L (Rabiner's end-state constraint for left-to-right
  /// models: beta_T(i) = 0 for i != L, Viterbi ends in L). A point-to-point primitive's
  /// demonstrations all end at rest at their target, so the last state is the target; in a
  /// refinement both O_new and O_gen end in it, and its mean becomes their eta-weighted end.
  bool end_in_last_state = false;
};

/// How one forward-backward pass runs (see HmmConfig::log_domain, end_in_last_state).
struct PassOptions {
  bool log_domain = false;
  bool end_in_last_state = false;
};

inline PassOptions passOptions(const HmmConfig& config) {
  return PassOptions{config.log_domain, config.end_in_last_state};
}

/// One observed sequence: x is D x T (one column per sample), t its sample times (s, strictly
/// increasing), weight >= 0 the sequence's weight in the weighted likelihood sum_k w_k log p(O_k).
struct Sequence {
  Matrix x;
  Vector t;
  double weight = 1.0;
};

/// A Gaussian component of a state's emission: mean (D) and full covariance (D x D).
struct Gaussian {
  Vector mean;
  Matrix covariance;
};

/// A state's joint Gaussian over [s; x], s a scalar time variable (the local phase tau in
/// [0, 1] inside the state's Viterbi segments, or the global phase t / duration), x the
/// observation. Used by generation (GMR, algorithms note section 1.5).
struct TimeSpaceGaussian {
  double time_mean = 0.5;
  double time_variance = 1.0 / 12.0;
  /// Mean of x (D).
  Vector mean;
  /// Covariance between x and the time variable, Sigma_x s (D).
  Vector time_covariance;
  /// Covariance of x (D x D).
  Matrix covariance;
};

/// The parameters of a trained left-to-right HMM and its generation terms.
struct HmmModel {
  int num_states = 0;
  int num_mixtures = 0;
  int dim = 0;
  /// pi (L).
  Vector priors;
  /// A, row-stochastic (L x L), non-zero only on the diagonal and the first superdiagonal.
  Matrix transitions;
  /// c_im (L x M), rows sum to 1.
  Matrix mixture_weights;
  /// Emission Gaussians, state-major: component (i, m) at index i * M + m.
  std::vector<Gaussian> components;
  /// Per state: time-space Gaussian over [tau; x] (tau local to the state's segments).
  std::vector<TimeSpaceGaussian> local;
  /// Per state: time-space Gaussian over [phi; x] (phi = time / demonstration duration).
  std::vector<TimeSpaceGaussian> phase;
  /// Per state: weighted fraction of the training samples in the state's Viterbi segments.
  Vector occupancy;
  /// Per state: weighted mean duration of its Viterbi segments, s.
  Vector state_durations;
  /// Weighted mean duration of the training sequences, s (last t minus first t).
  double duration = 0.0;
  /// Weighted mean of the training sequences' last samples (D), the primitive's end point; in a
  /// refinement eta * end(O_new) + (1 - eta) * end(O_gen). Empty: not known (older models).
  /// Generation ends there (generation.hpp).
  Vector end_mean;
  /// Weighted mean sample period of the training sequences, s.
  double sample_period = 0.0;
  /// Reference of the covariance floor: mean per-dimension variance of the data of the first
  /// fit (unit^2); kept by refinements so covariances cannot collapse.
  double data_scale = 0.0;
  /// Weighted log-likelihood of the training sequences under these parameters.
  double log_likelihood = 0.0;
  /// EM iterations used for this model.
  int iterations = 0;

  /// The component index of state i, mixture m.
  int component(int i, int m) const { return i * num_mixtures + m; }
};

/// Buffers for forward/backward, emissions and Viterbi. Grows as needed; reuse it across calls.
struct HmmData {
  /// log b_i(o_t), L x T.
  Matrix log_emission;
  /// log N(o_t; mu_c, Sigma_c) + log c_c per component, (L*M) x T; filled only when M > 1 (with
  /// one component per state it is log_emission).
  Matrix log_component;
  /// Scaled forward variables alpha_t (columns sum to a value in (1e-280, 1]: each is
  /// p(o_1..t, q_t = i) divided by one positive factor per t), r_t(j) = b_j(o_t) times the
  /// factor of t (what the backward recursion applies; 0 for a state unreachable at t), backward
  /// variables with sum_i alpha_t(i) beta_t(i) = 1, posteriors gamma_t(i) (columns sum to 1),
  /// L x T. After a log-domain pass
  /// (log_domain_passes grew) alpha and beta hold log alpha and log beta instead.
  Matrix alpha;
  Matrix prediction;
  Matrix beta;
  Matrix gamma;
  /// Scratch of the scaled pass: max_i log b_i(o_t) (T), the transition band (a_ii, a_i,i+1)
  /// and per-sample values of the states (L x 2); of the log-domain pass: log a_ii, log a_i,i+1
  /// (L x 2).
  Vector emission_max;
  Matrix band;
  Matrix band_scratch;
  Matrix log_band;
  /// Number of passes so far that double-precision scaling could not hold and that ran in the
  /// log domain instead (diagnostics; the results are the same either way).
  long log_domain_passes = 0;
  /// Sum over t of xi_t(i, i) and xi_t(i, i + 1) of the last forwardBackward() (L x 2).
  Matrix xi_sum;
  /// Cholesky factors and log-determinants of the component covariances.
  std::vector<Matrix> cholesky;
  Vector log_det;
  /// Scratch of the emissions: per component the lower triangle of L_c^-1 by rows, L_c^-1 mu_c
  /// and the log normaliser plus log mixture weight (flat, L*M * (D(D+1)/2 + D + 1)); the
  /// observations per coordinate (T x D); the log densities per component, contiguous in time
  /// (T x L*M); a whitened coordinate (T).
  Vector emission_terms;
  Matrix coordinates;
  Matrix by_component;
  Vector whitened;
  /// Viterbi scores and back-pointers.
  Matrix delta;
  Eigen::MatrixXi psi;
  Matrix scratch;
};

/// Result of a forward-backward pass over one sequence.
struct ForwardBackwardResult {
  /// log p(O | lambda); -infinity if the sequence is impossible under the model.
  double log_likelihood = 0.0;
  /// Number of samples T.
  int num_samples = 0;
};

/// Checks a set of training sequences against a config: at least one sequence of positive
/// weight, same dimension D >= 1 everywhere, at least L samples each, finite values, strictly
/// increasing finite times, finite non-negative weights.
/// @throws kitt::core::ConfigError naming the sequence index, field and value.
void validateSequences(const HmmConfig& config, const std::vector<Sequence>& sequences);

/// k-bins initialisation: every sequence of positive weight is cut into L equal bins (and each
/// bin into M equal sub-bins); state i (component m) takes the weighted mean and covariance of
/// its bins; a_ii = 1 - L / T_mean (at least 0.5), a_i,i+1 = 1 - a_ii; pi = e_1.
/// @pre validateSequences(config, sequences) passes.
HmmModel initKbins(const HmmConfig& config, const std::vector<Sequence>& sequences);

/// Weighted mean per-dimension variance of the sequences' samples (unit^2).
double dataScale(const std::vector<Sequence>& sequences);

/// Computes log emissions, forward/backward variables, gamma and the xi sums of @p x (D x T)
/// into @p data; scaled (with a log-domain fallback) or in the log domain (options). With
/// end_in_last_state the result is log p(O, q_T = L) and gamma_T = e_L.
ForwardBackwardResult forwardBackward(const HmmModel& model, HmmData& data, const Matrix& x,
                                      const PassOptions& options = {});

/// The same pass on precomputed log emissions (L x T, in data.log_emission); used by
/// generation to run forward/backward on a temporal sequence.
ForwardBackwardResult forwardBackwardOnEmissions(const Vector& priors, const Matrix& transitions,
                                                 HmmData& data, int num_samples,
                                                 const PassOptions& options = {});

/// log p(x | model) (x is D x T).
double logLikelihood(const HmmModel& model, HmmData& data, const Matrix& x);

/// Most likely state sequence (log-domain Viterbi), one state index per column of x.
/// With @p end_in_last_state the path ends in state L.
std::vector<int> viterbi(const HmmModel& model, HmmData& data, const Matrix& x,
                         bool end_in_last_state = false);

/// Options of a Baum-Welch run.
struct BaumWelchOptions {
  /// Absolute covariance eigenvalue floor (unit^2); <= 0: config.covariance_floor * data scale.
  double floor = 0.0;
  /// States whose parameters (Gaussians and transition row) stay fixed; empty: none.
  std::vector<bool> frozen;
  /// If not null, receives the weighted log-likelihood before every M-step and at the end.
  std::vector<double>* history = nullptr;
};

/// Weighted Baum-Welch from @p initial (which must match config's L and M and the sequences'
/// D). Returns the model at the last E-step (its log_likelihood is exact for it). The local and
/// phase terms, occupancy and durations are then computed by computeTimeSpace().
/// @throws kitt::core::ConfigError on invalid config or sequences.
HmmModel baumWelch(const HmmConfig& config, const HmmModel& initial,
                   const std::vector<Sequence>& sequences, HmmData& data,
                   const BaumWelchOptions& options = {});

/// Fills model.local, model.phase, occupancy, state_durations, duration and sample_period from
/// the weighted Viterbi segmentations of the sequences (section 1.5 of the algorithms note). A
/// state with fewer than two Viterbi samples takes gamma-weighted (soft) statistics instead.
/// @p floor is the covariance eigenvalue floor (unit^2).
void computeTimeSpace(HmmModel& model, const std::vector<Sequence>& sequences, HmmData& data,
                      double floor, const PassOptions& options = {});

/// Batch fit: validate, k-bins, Baum-Welch, time-space terms. Deterministic (no randomness).
/// @throws kitt::core::ConfigError on invalid config or sequences.
HmmModel fit(const HmmConfig& config, const std::vector<Sequence>& sequences,
             std::vector<double>* history = nullptr);

/// Checks that a model is internally consistent (sizes, finite values, stochastic rows,
/// left-to-right, positive definite covariances); returns "" or the first problem found.
std::string checkModel(const HmmModel& model);

/// Clips the eigenvalues of a symmetric matrix to >= floor (and symmetrises it).
void floorCovariance(Matrix& covariance, double floor);

}  // namespace kitt::learner
