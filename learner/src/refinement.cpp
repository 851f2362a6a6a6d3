#include "kitt/learner/refinement.hpp"

#include <algorithm>
#include <cmath>

#include "kitt/core/check.hpp"

namespace kitt::learner {

using core::ConfigError;

namespace {

void differentiate(Trajectory& tr) {
  const auto n = tr.position.cols();
  tr.velocity.resize(tr.position.rows(), n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index a = std::max<Eigen::Index>(k - 1, 0), b = std::min<Eigen::Index>(k + 1, n - 1);
    tr.velocity.col(k) = (tr.position.col(b) - tr.position.col(a)) / (tr.t(b) - tr.t(a));
  }
}

// tr resampled at times q (tr's time axis scaled to q's span).
Trajectory resample(const Trajectory& tr, const Vector& q) {
  Trajectory out;
  out.t = q;
  const double span = tr.t(tr.t.size() - 1) - tr.t(0);
  const double q_span = q(q.size() - 1) - q(0);
  out.position.resize(tr.position.rows(), q.size());
  for (Eigen::Index k = 0; k < q.size(); ++k) {
    const double u = q_span > 0.0 ? (q(k) - q(0)) / q_span : 0.0;
    out.position.col(k) = interpolate(tr.t, tr.position, tr.t(0) + u * span);
  }
  out.sample_period = q.size() > 1 ? q_span / static_cast<double>(q.size() - 1) : 0.0;
  differentiate(out);
  return out;
}

}  // namespace

Trajectory spliceReference(const Trajectory& previous, const Trajectory& generated,
                           double correction_start, double blend) {
  KITT_DEMAND(previous.position.cols() == generated.position.cols());
  Trajectory out = generated;
  for (Eigen::Index k = 0; k < out.t.size(); ++k) {
    const double u = blend > 0.0 ? std::clamp((out.t(k) - correction_start) / blend, 0.0, 1.0)
                                 : (out.t(k) >= correction_start ? 1.0 : 0.0);
    const double s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    out.position.col(k) = (1.0 - s) * previous.position.col(k) + s * generated.position.col(k);
  }
  differentiate(out);
  return out;
}

Trajectory referenceTrajectory(const HmmModel& model, const Trajectory* stored,
                               const GenerationRequest& request) {
  const Trajectory gen = generate(model, request);
  if (stored == nullptr || stored->t.size() < 2) return gen;
  return resample(*stored, gen.t);
}

RefinementResult refine(const HmmModel& current, const Sequence& corrected,
                        double correction_start, const RefinementConfig& config,
                        const Trajectory* current_reference) {
  if (!std::isfinite(config.eta) || config.eta < 0.0 || config.eta > 1.0) {
    throw ConfigError("refine: eta = " + std::to_string(config.eta) + ", expected 0..1");
  }
  const std::string problem = checkModel(current);
  if (!problem.empty()) throw ConfigError("refine: invalid model: " + problem);
  if (corrected.x.rows() != current.dim) {
    throw ConfigError("refine: corrected execution has dimension " +
                      std::to_string(corrected.x.rows()) + ", the model " +
                      std::to_string(current.dim));
  }
  HmmConfig hmm = config.hmm;
  hmm.num_states = current.num_states;
  hmm.num_mixtures = current.num_mixtures;
  // A corrected execution departs from the model by construction: the scaled pass can lose
  // the path that explains it for good (on the recorded correction of the learner's hmm_test:
  // log-likelihood -69609 scaled against -27674 exact), so refinement runs in the log domain.
  hmm.log_domain = true;
  // Both sequences end in the last state: its mean becomes the eta-weighted end point (the
  // refined release), instead of O_new and O_gen ending in different states that generation
  // then mixes.
  hmm.end_in_last_state = true;
  validateSequences(hmm, {Sequence{corrected.x, corrected.t, 1.0}});

  RefinementResult result;
  const auto T = corrected.x.cols();
  // Times from 0, the execution's clock.
  const Vector t = corrected.t.array() - corrected.t(0);
  GenerationRequest request;
  request.method = config.method;
  request.duration = t(T - 1);
  request.num_samples = static_cast<int>(T);
  const Trajectory gen = referenceTrajectory(current, current_reference, request);
  result.generated.x = gen.position;
  result.generated.t = t;
  result.generated.weight = 1.0 - config.eta;
  const std::vector<Sequence> sequences = {Sequence{corrected.x, t, config.eta},
                                           result.generated};

  HmmData data;
  BaumWelchOptions options;
  options.floor = std::max(hmm.covariance_floor * current.data_scale, 1e-12);
  options.history = &result.history;
  if (config.freeze_before_correction && correction_start >= 0.0) {
    const std::vector<int> path = viterbi(current, data, corrected.x, hmm.end_in_last_state);
    Eigen::Index first = 0;
    while (first < T && t(first) < correction_start) ++first;
    options.frozen.assign(static_cast<size_t>(current.num_states), false);
    std::vector<Eigen::Index> last(static_cast<size_t>(current.num_states), -1);
    for (Eigen::Index k = 0; k < T; ++k) last[static_cast<size_t>(path[static_cast<size_t>(k)])] = k;
    // A state is frozen if all its samples precede the correction, and so do all earlier
    // states' (left-to-right: a prefix of the states).
    for (int i = 0; i < current.num_states; ++i) {
      const Eigen::Index l = last[static_cast<size_t>(i)];
      if (l < 0 || l >= first) break;
      options.frozen[static_cast<size_t>(i)] = true;
      ++result.frozen_states;
    }
  }
  HmmModel model = baumWelch(hmm, current, sequences, data, options);
  computeTimeSpace(model, sequences, data, options.floor, passOptions(hmm));
  model.data_scale = current.data_scale;
  if (result.frozen_states > 0) {
    // Frozen states keep their generation terms and their share of the occupancy; the other
    // states share the rest in their new proportions.
    double frozen_share = 0.0, free_share = 0.0;
    for (int i = 0; i < model.num_states; ++i) {
      if (options.frozen[static_cast<size_t>(i)]) {
        model.local[static_cast<size_t>(i)] = current.local[static_cast<size_t>(i)];
        model.phase[static_cast<size_t>(i)] = current.phase[static_cast<size_t>(i)];
        model.state_durations(i) = current.state_durations(i);
        model.occupancy(i) = current.occupancy(i);
        frozen_share += current.occupancy(i);
      } else {
        free_share += model.occupancy(i);
      }
    }
    if (free_share > 0.0 && frozen_share < 1.0) {
      for (int i = 0; i < model.num_states; ++i) {
        if (!options.frozen[static_cast<size_t>(i)]) {
          model.occupancy(i) *= (1.0 - frozen_share) / free_share;
        }
      }
    }
  }
  Trajectory generated_new = generate(model, request);
  generated_new.t = t;
  result.reference = config.splice_reference && correction_start >= 0.0
                         ? spliceReference(gen, generated_new, correction_start,
                                           kReferenceBlendTime)
                         : generated_new;
  result.reference.t = t;
  result.model = std::move(model);
  return result;
}

}  // namespace kitt::learner
