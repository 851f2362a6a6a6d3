#pragma once
/// @file
/// Incremental refinement with a forgetting factor eta (paper section on refinement; algorithms
/// note section 1.3): weighted Baum-Welch on two sequences, the corrected execution O_new
/// (weight eta) and the trajectory O_gen generated from the current model (weight 1 - eta),
/// starting from the current model.
///
/// Normalisation when lengths differ: O_gen is generated with exactly the samples and the
/// duration of O_new, so both sequences have the same length and the per-sequence weights eta
/// and 1 - eta are also the per-sample weights ("eta of the information comes from the new
/// demonstration" whatever the lengths).
///
/// Covariances cannot collapse onto the noise-free O_gen: the eigenvalue floor keeps the
/// reference data scale of the first fit (model.data_scale), not the scale of the two sequences.
///
/// Raw refinement (RefinementConfig::raw): no reference splice and no end anchor; the new
/// reference is the refined model's own generation, and the model is changed by an eta-weighted,
/// time-aligned incremental M-step (RawUpdate; learner/README.md has the measured attempts).
/// correctionStart() finds where a corrected execution leaves the reference it executed.
///
/// RT-safe: no.

#include <vector>

#include "kitt/learner/generation.hpp"
#include "kitt/learner/hmm.hpp"

namespace kitt::learner {

/// How a raw refinement (RefinementConfig::raw) changes the model; learner/README.md has the
/// measured attempts.
enum class RawUpdate {
  /// Weighted Baum-Welch on {O_new: eta, O_gen: 1 - eta} and new time-space terms from both
  /// (the engineered path's model), without its splice and end anchor.
  kRefit,
  /// Incremental M-step of each state's time-space regression, time-aligned: the corrected
  /// execution is O_gen plus a residual r(t) = O_new(t) - O_gen(t); O_gen's sufficient
  /// statistics are the current model's own (not re-estimated from the generated curve), so
  /// every state's regression line moves by eta times the weighted least-squares line of r
  /// under the state's generation responsibility h_i(t); durations and h stay as they are.
  kResidualState,
  /// As kResidualState, but the lines of all states are fitted to r jointly (least squares of
  /// sum_i h_i(t) line_i(t) against r(t)).
  kResidualJoint,
};

/// Where the end point of a raw refinement comes from.
enum class RawEnd {
  /// The model's end point moves with its generation: the batch fit's end correction
  /// (end_mean minus the regression's own end) is kept as it is.
  kFollowGeneration,
  /// No end point (end_mean cleared): the regression's own end.
  kNone,
};

struct RefinementConfig {
  /// Forgetting factor eta in [0, 1]: weight of the corrected execution.
  double eta = 0.5;
  /// EM settings (num_states/num_mixtures are taken from the model). The tolerance is looser
  /// than a batch fit's: starting from the current model, the gain after ~10 iterations is a
  /// slow creep that moves the end point by < 0.5 mm (learner/README.md).
  HmmConfig hmm = [] {
    HmmConfig c;
    c.tolerance = 1e-3;
    return c;
  }();
  /// Method that generates O_gen from the current model.
  GenerationMethod method = kDefaultGenerationMethod;
  /// Keep the parameters of the states whose Viterbi segment on O_new ends before the
  /// correction started (they are only re-estimated on data that both sequences share), so
  /// that the motion before the correction stays unchanged.
  bool freeze_before_correction = false;
  /// Take the new reference from the current one before the correction start (spliceReference,
  /// RefinementResult::reference). false: the new model's generation alone.
  bool splice_reference = true;
  /// Raw refinement (kitt-learn refine --raw, learner parameter raw): no splice, no end
  /// anchor; the reference is the refined model's own generation (splice_reference and
  /// freeze_before_correction are ignored). Needs a phase generation method.
  bool raw = false;
  RawUpdate raw_update = RawUpdate::kResidualJoint;
  RawEnd raw_end = RawEnd::kFollowGeneration;
  /// Raw: the residual before the correction start counts as 0 (the human did not teach
  /// there; what remains is tracking error). Ignored when the start is unknown (< 0).
  bool raw_time_local = true;
  /// Raw, kResidual*: weight of each sample before the correction start in the fit of the
  /// residual, relative to the samples after it (>= 1; with raw_time_local). Larger keeps the
  /// motion before the correction closer to the executed one when the correction begins
  /// abruptly, at the price of a correction that the refined motion takes up later.
  double raw_before_weight = 1000.0;
};

/// How the start of a correction is found when it is not given (correctionStart()).
struct CorrectionDetection {
  /// Deviation |O_new(t) - reference(t)| that counts as a departure, m (> 0).
  double threshold = 0.003;
  /// The deviation stays above threshold for at least this long, s (>= 0): a shorter excursion
  /// (a tracking transient, noise) is not a correction.
  double window = 0.2;
  /// The correction starts at the last sample before the departure whose deviation is at most
  /// this, m (0 <= onset <= threshold): where the human's push began to take the arm away.
  double onset = 0.001;
};

/// Where the corrected execution @p corrected (D x T, times from its first sample) leaves the
/// @p reference it executed (sampled at the same times): the first sample from which the
/// deviation stays above detection.threshold for detection.window seconds, moved back to the
/// last sample at or before it whose deviation is <= detection.onset. Returns that time (s,
/// from the first sample), or -1 if the execution never leaves the reference.
/// @throws kitt::core::ConfigError if a detection field is out of range (names field, value,
///   limit) or the sizes differ.
double correctionStart(const Matrix& reference, const Sequence& corrected,
                       const CorrectionDetection& detection = {});

/// correctionStart() of @p corrected against the reference of the current version as refine()
/// takes it (@p current_reference resampled at the corrected execution's times, or the model's
/// generation by @p method if null). Times from the corrected execution's first sample, s;
/// -1 if it never leaves the reference.
/// @throws kitt::core::ConfigError as correctionStart() and generate().
double detectCorrectionStart(const HmmModel& current, const Sequence& corrected,
                             GenerationMethod method, const Trajectory* current_reference,
                             const CorrectionDetection& detection = {});

/// Blend window after the correction start in which the reference passes from the previous
/// reference to the new model's trajectory (quintic smoothstep), s.
inline constexpr double kReferenceBlendTime = 0.5;

struct RefinementResult {
  HmmModel model;
  /// The new reference trajectory at O_new's sample times: the previous reference unchanged
  /// before the correction start, then blended (kReferenceBlendTime) into the trajectory
  /// generated from the new model. Re-fitting the HMM moves its own generation by a few mm even
  /// where both sequences agree (GMR output is not a fixed point of EM), so the part before the
  /// correction is taken from the previous reference: it stays exactly unchanged. Raw: the new
  /// model's generation alone.
  Trajectory reference;
  /// O_gen, the trajectory generated from the current model at O_new's samples.
  Sequence generated;
  /// Weighted log-likelihood per EM iteration.
  std::vector<double> history;
  /// Number of states kept frozen.
  int frozen_states = 0;
};

/// Refines @p current with the corrected execution @p corrected (D x T, times from the start of
/// the execution, s). @p correction_start is the time (s, same clock) at which the human's
/// correction began; a negative value means unknown (nothing frozen).
/// @throws kitt::core::ConfigError if eta is outside [0, 1], the dimensions differ, the
///   sequence is invalid (validateSequences) or the model is invalid (checkModel).
/// @p current_reference is the reference trajectory of the current version (what was executed);
/// null: generated from @p current. It is O_gen (resampled at O_new's sample times).
RefinementResult refine(const HmmModel& current, const Sequence& corrected,
                        double correction_start, const RefinementConfig& config,
                        const Trajectory* current_reference = nullptr);

/// The reference of a version at a request's samples: @p stored (a refined version's
/// reference) time-scaled to the requested duration and resampled, or generate(model, request)
/// if @p stored is null. Velocities by central differences.
Trajectory referenceTrajectory(const HmmModel& model, const Trajectory* stored,
                               const GenerationRequest& request);

/// previous before @p correction_start, then a quintic smoothstep over @p blend seconds into
/// @p generated (both at the same sample times).
Trajectory spliceReference(const Trajectory& previous, const Trajectory& generated,
                           double correction_start, double blend);

}  // namespace kitt::learner
