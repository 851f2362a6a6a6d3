#pragma once
/// @file
/// Generation of a reference trajectory from a trained HMM (Gaussian mixture regression on the
/// per-state time-space Gaussians), by the paper's method and the variants of the algorithms
/// note section 1.6. learner/README.md has the measured reproduction error of each.
///
/// RT-safe: no (allocates the output).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kitt/learner/hmm.hpp"

namespace kitt::learner {

/// How the state responsibilities h_i(t) and the time variable are obtained.
enum class GenerationMethod {
  /// The paper read literally: deterministic state sequence with d_i = 1/(1 - a_ii), local
  /// time tau 0 -> 1 per state, h_i from forward/backward with emissions N(tau; mu_tau,i,
  /// sigma_tau,i) on that temporal sequence, GMR on [tau; x].
  kPaper,
  /// Same deterministic sequence, h_i = indicator of the current state (hard switching).
  kHard,
  /// Same deterministic sequence, boundaries softened by a Gaussian CDF (std = 10 % of the
  /// mean state duration); each state's regression line is extended across its boundaries.
  kSoft,
  /// Global phase phi = t / duration instead of tau, h_i from forward/backward with emissions
  /// N(phi; mu_phi,i, sigma_phi,i) and transitions matching the Viterbi state durations.
  kPhaseForwardBackward,
  /// Global phase, plain GMR weights h_i ~ occupancy_i N(phi; mu_phi,i, sigma_phi,i).
  kPhaseGmr,
};

/// The method with the lowest measured reproduction error (learner/README.md).
inline constexpr GenerationMethod kDefaultGenerationMethod = GenerationMethod::kPhaseGmr;

/// Names used on the command line, in model files and in primitive_t.generation_method:
/// "paper", "hard", "soft", "phase-fb", "phase-gmr".
std::string_view methodName(GenerationMethod method);
std::optional<GenerationMethod> methodFromName(std::string_view name);
/// Every method, in declaration order.
std::vector<GenerationMethod> allMethods();

/// What to generate.
struct GenerationRequest {
  GenerationMethod method = kDefaultGenerationMethod;
  /// Duration of the trajectory, s; <= 0: the model's (the demonstrations') duration.
  double duration = 0.0;
  /// Sample period, s (> 0).
  double sample_period = 0.01;
  /// If > 1: exactly this many samples spread over the duration (sample_period is then
  /// duration / (num_samples - 1)).
  int num_samples = 0;
};

/// A generated trajectory: time t (s, from 0), position (D x N, units of the data), velocity
/// (D x N, units/s, central differences; one-sided at the ends).
struct Trajectory {
  Vector t;
  Matrix position;
  Matrix velocity;
  double sample_period = 0.0;
};

/// Generates the reference trajectory. Deterministic.
/// @throws kitt::core::ConfigError if the request is invalid (non-positive period, duration or
///   model duration, more than 10^7 samples) or checkModel(model) fails.
Trajectory generate(const HmmModel& model, const GenerationRequest& request);

/// The responsibilities h_i(t) (L x N, columns sum to 1) that generation by a phase method
/// (kPhaseGmr or kPhaseForwardBackward) gives the states at the times @p t (s, from 0, N >= 2;
/// phase phi = t / t(N - 1)). Deterministic.
/// @pre checkModel(model) is empty and method is a phase method.
Matrix phaseResponsibilities(const HmmModel& model, GenerationMethod method, const Vector& t);

/// Reproduction error of a trajectory against demonstrations: every demonstration and the
/// trajectory are resampled (linear interpolation) on the same normalised time grid of
/// num_grid points; the mean demonstration is the pointwise mean.
struct ReproductionError {
  /// sqrt(mean over the grid of |x_gen - x_mean|^2), units of the data.
  double rmse = 0.0;
  /// Largest |x(k + 1) - x(k)| between consecutive samples of the trajectory itself.
  double max_step = 0.0;
  /// The same for the mean demonstration resampled at the trajectory's sample count.
  double mean_demo_max_step = 0.0;
  /// |x_gen(end) - x_mean(end)|.
  double end_error = 0.0;
};

/// @pre every sequence has the trajectory's dimension and >= 2 samples.
ReproductionError measureReproduction(const Trajectory& trajectory,
                                      const std::vector<Sequence>& demonstrations,
                                      int num_grid = 200);

/// Linear interpolation of the columns of x (sampled at strictly increasing t) at time q,
/// clamped to the ends.
Vector interpolate(const Vector& t, const Matrix& x, double q);

}  // namespace kitt::learner
