// Baum-Welch, k-bins, Viterbi and the weighted-sequence semantics of the HMM.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <random>

#include "kitt/core/check.hpp"
#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/hmm.hpp"
#include "kitt/learner/model_file.hpp"
#include "kitt/learner/refinement.hpp"
#include "kitt/test/paths.hpp"
#include "synthetic.hpp"

namespace kitt::learner {
namespace {

// A known 3-state left-to-right HMM in 2-D with well separated means.
HmmModel knownModel() {
  HmmModel m;
  m.num_states = 3;
  m.num_mixtures = 1;
  m.dim = 2;
  m.priors = Vector::Zero(3);
  m.priors(0) = 1.0;
  m.transitions = Matrix::Zero(3, 3);
  m.transitions << 0.95, 0.05, 0.0,  //
      0.0, 0.97, 0.03,               //
      0.0, 0.0, 1.0;
  m.mixture_weights = Matrix::Ones(3, 1);
  Matrix c0(2, 2), c1(2, 2), c2(2, 2);
  c0 << 0.04, 0.01, 0.01, 0.02;
  c1 << 0.02, -0.005, -0.005, 0.03;
  c2 << 0.01, 0.0, 0.0, 0.01;
  m.components = {Gaussian{Eigen::Vector2d(0.0, 0.0), c0}, Gaussian{Eigen::Vector2d(2.0, 1.0), c1},
                  Gaussian{Eigen::Vector2d(4.0, -1.0), c2}};
  return m;
}

Sequence sample(const HmmModel& m, int T, std::mt19937& rng) {
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> u01;
  Sequence s;
  s.x.resize(m.dim, T);
  s.t.resize(T);
  int state = 0;
  std::vector<Matrix> chol;
  for (const auto& g : m.components) chol.push_back(Eigen::LLT<Matrix>(g.covariance).matrixL());
  for (int t = 0; t < T; ++t) {
    if (t > 0 && state + 1 < m.num_states && u01(rng) > m.transitions(state, state)) ++state;
    Vector z(m.dim);
    for (int d = 0; d < m.dim; ++d) z(d) = n01(rng);
    s.x.col(t) = m.components[static_cast<size_t>(state)].mean + chol[static_cast<size_t>(state)] * z;
    s.t(t) = 0.01 * t;
  }
  return s;
}

void expectModelsNear(const HmmModel& a, const HmmModel& b, double tol) {
  ASSERT_EQ(a.num_states, b.num_states);
  EXPECT_NEAR((a.transitions - b.transitions).cwiseAbs().maxCoeff(), 0.0, tol);
  EXPECT_NEAR((a.priors - b.priors).cwiseAbs().maxCoeff(), 0.0, tol);
  for (size_t c = 0; c < a.components.size(); ++c) {
    EXPECT_NEAR((a.components[c].mean - b.components[c].mean).cwiseAbs().maxCoeff(), 0.0, tol);
    EXPECT_NEAR(
        (a.components[c].covariance - b.components[c].covariance).cwiseAbs().maxCoeff(), 0.0,
        tol * a.data_scale);
  }
  for (size_t i = 0; i < a.phase.size(); ++i) {
    EXPECT_NEAR((a.phase[i].mean - b.phase[i].mean).cwiseAbs().maxCoeff(), 0.0, tol);
    EXPECT_NEAR(a.phase[i].time_mean, b.phase[i].time_mean, tol);
  }
  EXPECT_NEAR(a.log_likelihood, b.log_likelihood, tol * std::abs(a.log_likelihood) + tol);
}

TEST(Hmm, LogLikelihoodNeverDecreases) {
  for (int mixtures : {1, 2}) {
    HmmConfig config;
    config.num_mixtures = mixtures;
    config.tolerance = 0.0;
    config.max_iterations = 40;
    std::vector<double> history;
    const HmmModel model = fit(config, test::pickPlaceDemos(5, 7), &history);
    ASSERT_GE(history.size(), 10u);
    for (size_t k = 1; k < history.size(); ++k) {
      // Relative slack for rounding only.
      EXPECT_GE(history[k], history[k - 1] - 1e-9 * std::abs(history[k - 1]))
          << "M = " << mixtures << ", iteration " << k;
    }
    EXPECT_GT(history.back(), history.front());
    EXPECT_EQ(checkModel(model), "");
  }
}

TEST(Hmm, RecoversAKnownLeftToRightHmm) {
  const HmmModel truth = knownModel();
  std::mt19937 rng(42);
  std::vector<Sequence> seqs;
  for (int k = 0; k < 100; ++k) seqs.push_back(sample(truth, 150, rng));
  HmmConfig config;
  config.num_states = 3;
  config.covariance_floor = 1e-4;
  const HmmModel model = fit(config, seqs);
  for (int i = 0; i < 3; ++i) {
    const auto& g = model.components[static_cast<size_t>(i)];
    const auto& h = truth.components[static_cast<size_t>(i)];
    EXPECT_LT((g.mean - h.mean).norm(), 0.03) << "state " << i;
    EXPECT_LT((g.covariance - h.covariance).cwiseAbs().maxCoeff(), 0.004) << "state " << i;
    EXPECT_NEAR(model.transitions(i, i), truth.transitions(i, i), 0.012) << "state " << i;
  }
  // The model explains held-out data about as well as the truth.
  HmmData data;
  const Sequence test = sample(truth, 150, rng);
  EXPECT_NEAR(logLikelihood(model, data, test.x), logLikelihood(truth, data, test.x),
              0.02 * std::abs(logLikelihood(truth, data, test.x)));
}

TEST(Hmm, TransitionsStayLeftToRight) {
  HmmConfig config;
  config.num_states = 7;
  const HmmModel model = fit(config, test::pickPlaceDemos(5, 11));
  for (int i = 0; i < 7; ++i) {
    for (int j = 0; j < 7; ++j) {
      if (j != i && j != i + 1) {
        EXPECT_EQ(model.transitions(i, j), 0.0) << i << "->" << j;
      }
    }
    EXPECT_NEAR(model.transitions.row(i).sum(), 1.0, 1e-12);
  }
  EXPECT_EQ(model.transitions(6, 6), 1.0);
  EXPECT_EQ(model.priors(0), 1.0);
  EXPECT_EQ(checkModel(model), "");
}

TEST(Hmm, ViterbiIsMonotoneAndVisitsEveryState) {
  const std::vector<Sequence> seqs = test::pickPlaceDemos(5, 3);
  const HmmModel model = fit(HmmConfig{}, seqs);
  HmmData data;
  const std::vector<int> path = viterbi(model, data, seqs[0].x);
  EXPECT_EQ(path.front(), 0);
  EXPECT_EQ(path.back(), 6);
  for (size_t k = 1; k < path.size(); ++k) {
    EXPECT_TRUE(path[k] == path[k - 1] || path[k] == path[k - 1] + 1) << k;
  }
  // Durations are positive and add up to the demonstration duration.
  EXPECT_NEAR(model.state_durations.sum(), model.duration + model.sample_period, 0.3);
  EXPECT_NEAR(model.occupancy.sum(), 1.0, 1e-12);
}

TEST(Hmm, WeightZeroChangesNothing) {
  std::vector<Sequence> seqs = test::pickPlaceDemos(4, 5);
  const HmmModel reference = fit(HmmConfig{}, seqs);
  std::vector<Sequence> with_zero = seqs;
  Sequence other = test::sCurveDemos(1, 9)[0];
  other.x.conservativeResize(3, Eigen::NoChange);
  other.x.row(2).setConstant(5.0);
  other.weight = 0.0;
  with_zero.push_back(other);
  const HmmModel model = fit(HmmConfig{}, with_zero);
  expectModelsNear(model, reference, 1e-12);
  EXPECT_EQ(model.iterations, reference.iterations);
}

TEST(Hmm, DuplicateEqualsWeightTwo) {
  std::vector<Sequence> seqs = test::pickPlaceDemos(3, 21);
  std::vector<Sequence> duplicated = seqs;
  duplicated.push_back(seqs[1]);
  std::vector<Sequence> weighted = seqs;
  weighted[1].weight = 2.0;
  HmmConfig config;
  config.tolerance = 0.0;
  config.max_iterations = 25;  // same iteration count on both sides
  expectModelsNear(fit(config, duplicated), fit(config, weighted), 1e-9);
}

TEST(Hmm, SameInputsGiveTheSameModel) {
  const std::vector<Sequence> seqs = test::pickPlaceDemos(5, 8);
  const HmmModel a = fit(HmmConfig{}, seqs);
  const HmmModel b = fit(HmmConfig{}, seqs);
  expectModelsNear(a, b, 0.0);
}

TEST(Hmm, CovarianceFloorIsRelativeToTheDataScale) {
  // Constant data: without a floor the covariances would be singular.
  Sequence s;
  s.x = Matrix::Constant(3, 100, 0.5);
  s.x.row(0) = Vector::LinSpaced(100, 0.0, 1.0).transpose();
  s.t = Vector::LinSpaced(100, 0.0, 0.99);
  HmmConfig config;
  config.covariance_floor = 1e-2;
  const HmmModel model = fit(config, {s});
  EXPECT_EQ(checkModel(model), "");
  const double floor = config.covariance_floor * model.data_scale;
  for (const auto& g : model.components) {
    Eigen::SelfAdjointEigenSolver<Matrix> eig(g.covariance);
    EXPECT_GE(eig.eigenvalues().minCoeff(), floor * (1.0 - 1e-9));
  }
  // The same data in mm gives the same model in mm (the floor scales with the data).
  Sequence mm = s;
  mm.x *= 1000.0;
  const HmmModel scaled = fit(config, {mm});
  for (size_t c = 0; c < model.components.size(); ++c) {
    EXPECT_NEAR((scaled.components[c].mean / 1000.0 - model.components[c].mean).norm(), 0.0,
                1e-9);
    EXPECT_NEAR((scaled.components[c].covariance / 1e6 - model.components[c].covariance).norm(),
                0.0, 1e-9);
  }
}

// One M-step against the weighted moments of the posteriors, summed here sample by sample: the
// statistics of 3-D data go through the E-step's fixed-size kernel, 2-D data through the general
// product.
TEST(Hmm, OneStepEqualsTheWeightedMomentsOfThePosteriors) {
  for (const int dim : {3, 2}) {
    SCOPED_TRACE("D = " + std::to_string(dim));
    std::vector<Sequence> seqs = test::pickPlaceDemos(3, 11, 400);
    seqs[1].x = seqs[1].x.leftCols(350).eval();
    seqs[1].t = seqs[1].t.head(350).eval();
    const double weights[] = {1.0, 0.5, 2.0};
    for (size_t k = 0; k < seqs.size(); ++k) {
      seqs[k].x = seqs[k].x.topRows(dim).eval();
      seqs[k].weight = weights[k];
    }
    HmmConfig config;
    config.num_states = 5;
    config.max_iterations = 1;
    config.min_iterations = 1;
    config.tolerance = 0.0;
    const HmmModel init = initKbins(config, seqs);
    HmmData data;
    BaumWelchOptions options;
    options.floor = 1e-15;  // not in effect
    const HmmModel one = baumWelch(config, init, seqs, data, options);
    ASSERT_EQ(one.iterations, 1);
    for (int i = 0; i < config.num_states; ++i) {
      double n = 0.0;
      Vector s1 = Vector::Zero(dim);
      Matrix s2 = Matrix::Zero(dim, dim);
      for (const Sequence& s : seqs) {
        forwardBackward(init, data, s.x);
        for (Eigen::Index t = 0; t < s.x.cols(); ++t) {
          const double g = s.weight * data.gamma(i, t);
          n += g;
          s1 += g * s.x.col(t);
          s2 += g * s.x.col(t) * s.x.col(t).transpose();
        }
      }
      const Vector mean = s1 / n;
      const Matrix covariance = s2 / n - mean * mean.transpose();
      const Gaussian& got = one.components[static_cast<size_t>(i)];
      EXPECT_LT((got.mean - mean).norm(), 1e-9 * mean.norm()) << "state " << i;
      EXPECT_LT((got.covariance - covariance).norm(), 1e-7 * covariance.norm()) << "state " << i;
    }
  }
}

TEST(Hmm, MixturesAndOtherDimensionsWork) {
  HmmConfig config;
  config.num_states = 5;
  config.num_mixtures = 3;
  const std::vector<Sequence> planar = test::sCurveDemos(4, 2);
  const HmmModel model = fit(config, planar);
  EXPECT_EQ(model.dim, 2);
  EXPECT_EQ(model.components.size(), 15u);
  EXPECT_EQ(checkModel(model), "");
  // One-dimensional data.
  std::vector<Sequence> line = planar;
  for (auto& s : line) s.x = Matrix(s.x.row(0));
  EXPECT_EQ(checkModel(fit(HmmConfig{}, line)), "");
}

// Brute force over every state path of a short sequence: log p(O) (or log p(O, q_T = L)) and
// gamma.
void bruteForce(const HmmModel& m, const Matrix& x, bool end_in_last, double& log_p,
                Matrix& gamma) {
  const int L = m.num_states;
  const auto T = static_cast<int>(x.cols());
  HmmData data;
  forwardBackward(m, data, x);  // fills log_emission
  std::vector<int> path(static_cast<size_t>(T), 0);
  std::vector<double> terms;
  std::vector<std::vector<int>> paths;
  std::function<void(int)> walk = [&](int t) {
    if (t == T) {
      if (end_in_last && path.back() != L - 1) return;
      double lp = std::log(m.priors(path[0])) + data.log_emission(path[0], 0);
      for (int k = 1; k < T; ++k) {
        lp += std::log(m.transitions(path[static_cast<size_t>(k - 1)], path[static_cast<size_t>(k)])) +
              data.log_emission(path[static_cast<size_t>(k)], k);
      }
      terms.push_back(lp);
      paths.push_back(path);
      return;
    }
    const int from = t == 0 ? 0 : path[static_cast<size_t>(t - 1)];
    for (int j = from; j <= std::min(from + (t == 0 ? 0 : 1), L - 1); ++j) {
      path[static_cast<size_t>(t)] = j;
      walk(t + 1);
    }
  };
  walk(0);
  const double mx = *std::max_element(terms.begin(), terms.end());
  double sum = 0.0;
  for (double v : terms) sum += std::exp(v - mx);
  log_p = mx + std::log(sum);
  gamma = Matrix::Zero(L, T);
  for (size_t k = 0; k < terms.size(); ++k) {
    for (int t = 0; t < T; ++t) gamma(paths[k][static_cast<size_t>(t)], t) += std::exp(terms[k] - log_p);
  }
}

TEST(Hmm, ScaledAndLogDomainPassesAgreeWithBruteForce) {
  const HmmModel m = knownModel();
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const Sequence s = sample(m, 9, rng);
    for (bool end : {false, true}) {
      double log_p = 0.0;
      Matrix gamma;
      bruteForce(m, s.x, end, log_p, gamma);
      for (bool log_domain : {false, true}) {
        HmmData data;
        const ForwardBackwardResult r = forwardBackward(m, data, s.x, PassOptions{log_domain, end});
        EXPECT_NEAR(r.log_likelihood, log_p, 1e-9 * std::abs(log_p))
            << "log domain " << log_domain << ", end " << end;
        EXPECT_LT((data.gamma - gamma).cwiseAbs().maxCoeff(), 1e-9)
            << "log domain " << log_domain << ", end " << end;
      }
      if (end) {
        const std::vector<int> path = viterbi(m, *std::make_unique<HmmData>(), s.x, true);
        EXPECT_EQ(path.back(), m.num_states - 1);
      }
    }
  }
}

// Three 1-D states 38 standard deviations apart, the data dwelling at each mean in turn: at every
// sample the next state is reachable with b_next / b_best = exp(-722), below the scaled pass's
// exp(-700) truncation (its backward factor comes from its own exp), the state after it at
// exp(-2888) (its factor is exactly 0). The scaled pass must still hold and agree with the log
// domain and with the sum over all paths.
TEST(Hmm, ScaledPassWithTruncatedStatesAgreesWithTheLogDomain) {
  HmmModel m;
  m.num_states = 3;
  m.num_mixtures = 1;
  m.dim = 1;
  m.priors = Vector::Zero(3);
  m.priors(0) = 1.0;
  m.transitions = Matrix::Zero(3, 3);
  m.transitions << 0.8, 0.2, 0.0,  //
      0.0, 0.7, 0.3,               //
      0.0, 0.0, 1.0;
  m.mixture_weights = Matrix::Ones(3, 1);
  const Matrix unit = Matrix::Identity(1, 1);
  m.components = {Gaussian{Vector::Constant(1, 0.0), unit}, Gaussian{Vector::Constant(1, 38.0), unit},
                  Gaussian{Vector::Constant(1, 76.0), unit}};
  Matrix x(1, 12);
  for (int t = 0; t < 12; ++t) x(0, t) = 38.0 * (t / 4) + 0.1 * (t % 2);
  for (bool end : {false, true}) {
    double log_p = 0.0;
    Matrix gamma;
    bruteForce(m, x, end, log_p, gamma);
    HmmData scaled, exact;
    const double a = forwardBackward(m, scaled, x, PassOptions{false, end}).log_likelihood;
    const double b = forwardBackward(m, exact, x, PassOptions{true, end}).log_likelihood;
    EXPECT_EQ(scaled.log_domain_passes, 0) << "end " << end;
    EXPECT_NEAR(a, log_p, 1e-12 * std::abs(log_p)) << "end " << end;
    EXPECT_NEAR(b, log_p, 1e-12 * std::abs(log_p)) << "end " << end;
    EXPECT_LT((scaled.gamma - gamma).cwiseAbs().maxCoeff(), 1e-12) << "end " << end;
    EXPECT_LT((scaled.xi_sum - exact.xi_sum).cwiseAbs().maxCoeff(), 1e-12) << "end " << end;
    // The truncated next state is reachable from t = 1 on: its factor r is positive, not 0.
    EXPECT_GT(scaled.prediction(1, 1), 0.0);
    EXPECT_EQ(scaled.prediction(2, 2), 0.0);
  }
}

TEST(Hmm, LogDomainEqualsScaledOnDemonstrations) {
  HmmConfig config;
  const std::vector<Sequence> demos = test::pickPlaceDemos(5, 3);
  const HmmModel model = fit(config, demos);
  for (const Sequence& s : demos) {
    HmmData scaled, exact;
    const double a = forwardBackward(model, scaled, s.x, PassOptions{false, false}).log_likelihood;
    const double b = forwardBackward(model, exact, s.x, PassOptions{true, false}).log_likelihood;
    EXPECT_NEAR(a, b, 1e-9 * std::abs(b));
    EXPECT_LT((scaled.gamma - exact.gamma).cwiseAbs().maxCoeff(), 1e-8);
    EXPECT_LT((scaled.xi_sum - exact.xi_sum).cwiseAbs().maxCoeff(), 1e-6 * static_cast<double>(s.x.cols()));
    EXPECT_EQ(scaled.log_domain_passes, 0);
  }
}

// A recorded corrected execution (the human pulled the release 17 cm away and held it there)
// and the model it was executed from: the scaled filter underflows the path that explains the
// dwell (an early state kept for seconds) and loses it for good, so its log-likelihood is far
// below the exact one; refinement therefore runs in the log domain and must converge.
TEST(Hmm, RefinementOfAFarCorrectionUsesTheExactLikelihood) {
  const PrimitiveModel pm = readModelFile(kitt::test::sourcePath("tests/data/learner/refine_far_model.json"));
  const Demonstration demo =
      readDemonstrationCsv(kitt::test::sourcePath("tests/data/learner/refine_far_correction.csv"));
  HmmData scaled, exact;
  const double a = forwardBackward(pm.hmm, scaled, demo.position, PassOptions{false, false}).log_likelihood;
  const double b = forwardBackward(pm.hmm, exact, demo.position, PassOptions{true, false}).log_likelihood;
  ASSERT_TRUE(std::isfinite(a) && std::isfinite(b));
  // Truncation only removes probability: the scaled value is a lower bound, here a poor one.
  EXPECT_GT(b - a, 1000.0) << "scaled " << a << ", exact " << b;

  RefinementConfig config;
  config.eta = 0.9;
  const RefinementResult r =
      refine(pm.hmm, Sequence{demo.position, demo.t, 1.0}, 2.7, config);
  ASSERT_GE(r.history.size(), 3u);
  for (size_t k = 1; k < r.history.size(); ++k) {
    EXPECT_GE(r.history[k], r.history[k - 1] - 1e-9 * std::abs(r.history[k - 1])) << k;
  }
  EXPECT_EQ(checkModel(r.model), "");
  // The refined model explains the correction far better than the executed one did.
  HmmData after;
  EXPECT_GT(forwardBackward(r.model, after, demo.position, PassOptions{true, false}).log_likelihood, b + 1000.0);
}

TEST(Hmm, InvalidInputIsRejectedWithANamedReason) {
  std::vector<Sequence> seqs = test::pickPlaceDemos(2, 1);
  HmmConfig config;
  std::vector<Sequence> bad = seqs;
  bad[1].x.conservativeResize(2, Eigen::NoChange);
  KITT_EXPECT_THROW_MSG(fit(config, bad), "sequence 1: dimension 2, expected 3");
  bad = seqs;
  bad[0].x(1, 10) = std::nan("");
  KITT_EXPECT_THROW_MSG(fit(config, bad), "sequence 0: non-finite sample");
  bad = seqs;
  bad[1].x.conservativeResize(Eigen::NoChange, 5);
  bad[1].t.conservativeResize(5);
  KITT_EXPECT_THROW_MSG(fit(config, bad), "fewer than the 7 states");
  bad = seqs;
  bad[0].t(4) = bad[0].t(3);
  KITT_EXPECT_THROW_MSG(fit(config, bad), "not strictly increasing at sample 4");
  bad = seqs;
  for (auto& s : bad) s.weight = 0.0;
  KITT_EXPECT_THROW_MSG(fit(config, bad), "every sequence has weight 0");
  config.num_states = 0;
  KITT_EXPECT_THROW_MSG(fit(config, seqs), "num_states = 0");
}

// Found by fuzz/learner_model_fuzz: a number that overflows a double escaped the readers as
// nlohmann::json::out_of_range instead of ConfigError "<file>: not valid JSON (...)".
TEST(Hmm, ModelAndDemonstrationFilesWithAnOverflowingNumberAreConfigErrors) {
  const std::string text = "{\"format\": \"kitt-model\", \"version\": 1e999}";
  EXPECT_THROW(parseModelJson(text, "m.json"), core::ConfigError);
  EXPECT_THROW(parseDemonstrationJson(text, "d.json", nullptr), core::ConfigError);
  KITT_EXPECT_THROW_MSG(parseModelJson(text, "m.json"), "m.json: not valid JSON");
  KITT_EXPECT_THROW_MSG(parseDemonstrationJson(text, "d.json", nullptr), "d.json: not valid JSON");
}

}  // namespace
}  // namespace kitt::learner
