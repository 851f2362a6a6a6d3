#include "kitt/learner/refinement.hpp"

#include <algorithm>
#include <array>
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

// End of the model's generation at @p request without its end point (the regression's own end).
Vector regressionEnd(const HmmModel& model, const GenerationRequest& request) {
  HmmModel unanchored = model;
  unanchored.end_mean.resize(0);
  const Trajectory tr = generate(unanchored, request);
  return tr.position.col(tr.position.cols() - 1);
}

// Lines of the residual r (D x T) per state (intercept at the state's mu_phi: D x L; slope per
// unit phase: D x L) under the responsibilities h (L x T) at phases phi (T), samples weighted
// by w (T).
void residualLines(const HmmModel& model, const Matrix& h, const Vector& phi, const Matrix& r,
                   const Vector& w, RawUpdate update, Matrix& intercept, Matrix& slope) {
  const int L = model.num_states;
  const auto D = r.rows(), T = r.cols();
  intercept = Matrix::Zero(D, L);
  slope = Matrix::Zero(D, L);
  if (update == RawUpdate::kResidualJoint) {
    // Basis h_i(t) and h_i(t) (phi_t - mu_phi,i): the GMR output is linear in the lines.
    Matrix F(T, 2 * L);
    for (int i = 0; i < L; ++i) {
      const double mu = model.phase[static_cast<size_t>(i)].time_mean;
      F.col(2 * i) = h.row(i).transpose();
      F.col(2 * i + 1) = h.row(i).transpose().cwiseProduct((phi.array() - mu).matrix());
    }
    const Matrix Fw = w.asDiagonal() * F;
    Matrix normal = F.transpose() * Fw;
    // A state without responsibility keeps its line (the ridge makes the system regular).
    normal.diagonal().array() += 1e-9 * (normal.trace() / static_cast<double>(2 * L) + 1e-300);
    const Eigen::LDLT<Matrix> ldlt(normal);
    const Matrix c = ldlt.solve(Fw.transpose() * r.transpose());  // 2L x D
    for (int i = 0; i < L; ++i) {
      intercept.col(i) = c.row(2 * i).transpose();
      slope.col(i) = c.row(2 * i + 1).transpose();
    }
    return;
  }
  for (int i = 0; i < L; ++i) {
    const Vector hw = h.row(i).transpose().cwiseProduct(w);
    const double n = hw.sum();
    if (!(n > 0.0)) continue;
    const double phi_mean = hw.dot(phi) / n;
    const Vector r_mean = r * hw / n;
    double s_pp = 0.0;
    Vector s_rp = Vector::Zero(D);
    for (Eigen::Index t = 0; t < T; ++t) {
      const double d = phi(t) - phi_mean;
      s_pp += hw(t) * d * d;
      s_rp += hw(t) * d * (r.col(t) - r_mean);
    }
    const double mu = model.phase[static_cast<size_t>(i)].time_mean;
    if (s_pp > 1e-12 * n) slope.col(i) = s_rp / s_pp;
    intercept.col(i) = r_mean + slope.col(i) * (mu - phi_mean);
  }
}

// The raw path's incremental update of the time-space terms and emissions (RawUpdate).
HmmModel residualUpdate(const HmmModel& current, const Matrix& h, const Vector& phi,
                        const Matrix& r, const Vector& w, const RefinementConfig& config) {
  HmmModel model = current;
  Matrix intercept, slope;
  residualLines(current, h, phi, r, w, config.raw_update, intercept, slope);
  const double eta = config.eta;
  for (int i = 0; i < model.num_states; ++i) {
    TimeSpaceGaussian& g = model.phase[static_cast<size_t>(i)];
    const Vector old_c = g.time_covariance;
    g.mean += eta * intercept.col(i);
    g.time_covariance += eta * slope.col(i) * g.time_variance;
    // The conditional covariance Sigma_xx - c c^T / sigma_ss stays as it is (positive).
    g.covariance += (g.time_covariance * g.time_covariance.transpose() -
                     old_c * old_c.transpose()) / g.time_variance;
    // Emissions and the local terms: the state's data, eta of it shifted by the residual
    // (mixture of the old Gaussian and the shifted one).
    const double mass = h.row(i).sum();
    if (!(mass > 0.0)) continue;
    const Vector r_mean = r * h.row(i).transpose() / mass;
    Matrix r_cov = Matrix::Zero(r.rows(), r.rows());
    for (Eigen::Index t = 0; t < r.cols(); ++t) {
      const Vector d = r.col(t) - r_mean;
      r_cov += h(i, t) * d * d.transpose();
    }
    r_cov /= mass;
    const Matrix spread = eta * r_cov + eta * (1.0 - eta) * r_mean * r_mean.transpose();
    for (int m = 0; m < model.num_mixtures; ++m) {
      Gaussian& e = model.components[static_cast<size_t>(model.component(i, m))];
      e.mean += eta * r_mean;
      e.covariance += spread;
    }
    TimeSpaceGaussian& l = model.local[static_cast<size_t>(i)];
    l.mean += eta * r_mean;
    l.covariance += spread;
  }
  return model;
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

double correctionStart(const Matrix& reference, const Sequence& corrected,
                       const CorrectionDetection& detection) {
  const auto check = [](const char* field, double v, double lo, double hi, const char* limit) {
    if (!std::isfinite(v) || v < lo || v > hi) {
      throw ConfigError(std::string("correctionStart: ") + field + " = " + std::to_string(v) +
                        ", expected " + limit);
    }
  };
  check("threshold", detection.threshold, 1e-300, 1e300, "> 0");
  check("window", detection.window, 0.0, 1e300, ">= 0");
  check("onset", detection.onset, 0.0, detection.threshold, "0..threshold");
  if (reference.rows() != corrected.x.rows() || reference.cols() != corrected.x.cols() ||
      corrected.t.size() != corrected.x.cols()) {
    throw ConfigError("correctionStart: reference is " + std::to_string(reference.rows()) + " x " +
                      std::to_string(reference.cols()) + ", the corrected execution " +
                      std::to_string(corrected.x.rows()) + " x " +
                      std::to_string(corrected.x.cols()) + " (" +
                      std::to_string(corrected.t.size()) + " times)");
  }
  const auto T = corrected.x.cols();
  if (T == 0) return -1.0;
  const Vector d = (corrected.x - reference).colwise().norm().transpose();
  Eigen::Index above = -1;  // first sample of the current run above the threshold
  for (Eigen::Index k = 0; k < T; ++k) {
    if (!(d(k) > detection.threshold)) {
      above = -1;
      continue;
    }
    if (above < 0) above = k;
    if (corrected.t(k) - corrected.t(above) >= detection.window) {
      Eigen::Index s = above;
      while (s > 0 && d(s) > detection.onset) --s;
      return corrected.t(s) - corrected.t(0);
    }
  }
  return -1.0;
}

Trajectory referenceTrajectory(const HmmModel& model, const Trajectory* stored,
                               const GenerationRequest& request) {
  const Trajectory gen = generate(model, request);
  if (stored == nullptr || stored->t.size() < 2) return gen;
  return resample(*stored, gen.t);
}

namespace {

// The request that generates a trajectory at the samples of @p t (s, from 0).
GenerationRequest requestAt(const Vector& t, GenerationMethod method) {
  GenerationRequest request;
  request.method = method;
  request.duration = t(t.size() - 1);
  request.num_samples = static_cast<int>(t.size());
  return request;
}

}  // namespace

double detectCorrectionStart(const HmmModel& current, const Sequence& corrected,
                             GenerationMethod method, const Trajectory* current_reference,
                             const CorrectionDetection& detection) {
  if (corrected.t.size() < 2 || corrected.t.size() != corrected.x.cols()) {
    throw ConfigError("detectCorrectionStart: " + std::to_string(corrected.t.size()) +
                      " times for " + std::to_string(corrected.x.cols()) +
                      " samples, expected the same number, at least 2");
  }
  const Vector t = corrected.t.array() - corrected.t(0);
  const Trajectory executed =
      referenceTrajectory(current, current_reference, requestAt(t, method));
  return correctionStart(executed.position, Sequence{corrected.x, t, 1.0}, detection);
}

namespace {

RefinementResult refineRaw(const HmmModel& current, const Matrix& x, const Vector& t,
                           const Trajectory& gen, double correction_start,
                           const RefinementConfig& config, const GenerationRequest& request,
                           RefinementResult result) {
  if (config.method != GenerationMethod::kPhaseGmr &&
      config.method != GenerationMethod::kPhaseForwardBackward) {
    throw ConfigError("refine: raw refinement needs a phase generation method (phase-gmr, "
                      "phase-fb), the model uses '" + std::string(methodName(config.method)) +
                      "'");
  }
  const std::vector<Sequence> sequences = {Sequence{x, t, config.eta}, result.generated};
  HmmModel model;
  HmmConfig hmm = config.hmm;
  hmm.num_states = current.num_states;
  hmm.num_mixtures = current.num_mixtures;
  hmm.log_domain = true;
  hmm.end_in_last_state = true;
  const double floor = std::max(hmm.covariance_floor * current.data_scale, 1e-12);
  HmmData data;
  if (config.raw_update == RawUpdate::kRefit) {
    BaumWelchOptions options;
    options.floor = floor;
    options.history = &result.history;
    model = baumWelch(hmm, current, sequences, data, options);
    computeTimeSpace(model, sequences, data, floor, passOptions(hmm));
    model.data_scale = current.data_scale;
  } else {
    Matrix r = x - gen.position;
    Vector w = Vector::Ones(t.size());
    if (config.raw_time_local && correction_start >= 0.0) {
      for (Eigen::Index k = 0; k < t.size() && t(k) < correction_start; ++k) {
        r.col(k).setZero();
        w(k) = config.raw_before_weight;
      }
    }
    const Vector phi = t / t(t.size() - 1);
    const Matrix h = phaseResponsibilities(current, config.method, t);
    model = residualUpdate(current, h, phi, r, w, config);
    for (const HmmModel* m : std::array<const HmmModel*, 2>{&current, &model}) {
      double ll = 0.0;
      for (const Sequence& s : sequences) {
        ll += s.weight * forwardBackward(*m, data, s.x, passOptions(hmm)).log_likelihood;
      }
      result.history.push_back(ll);
    }
    model.log_likelihood = result.history.back();
    model.iterations = 1;
  }
  if (config.raw_end == RawEnd::kNone || current.end_mean.size() != current.dim) {
    model.end_mean.resize(0);
  } else {
    model.end_mean =
        regressionEnd(model, request) + (current.end_mean - regressionEnd(current, request));
  }
  result.reference = generate(model, request);
  result.reference.t = t;
  result.model = std::move(model);
  return result;
}

}  // namespace

RefinementResult refine(const HmmModel& current, const Sequence& corrected,
                        double correction_start, const RefinementConfig& config,
                        const Trajectory* current_reference) {
  if (!std::isfinite(config.eta) || config.eta < 0.0 || config.eta > 1.0) {
    throw ConfigError("refine: eta = " + std::to_string(config.eta) + ", expected 0..1");
  }
  if (!std::isfinite(config.raw_before_weight) || config.raw_before_weight < 1.0) {
    throw ConfigError("refine: raw_before_weight = " + std::to_string(config.raw_before_weight) +
                      ", expected >= 1");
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
  const GenerationRequest request = requestAt(t, config.method);
  const Trajectory gen = referenceTrajectory(current, current_reference, request);
  result.generated.x = gen.position;
  result.generated.t = t;
  result.generated.weight = 1.0 - config.eta;
  const std::vector<Sequence> sequences = {Sequence{corrected.x, t, config.eta},
                                           result.generated};

  if (config.raw) {
    return refineRaw(current, corrected.x, t, gen, correction_start, config, request,
                     std::move(result));
  }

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
