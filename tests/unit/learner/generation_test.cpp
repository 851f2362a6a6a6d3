// Generation (every method) and refinement with the forgetting factor.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "kitt/core/check.hpp"
#include "kitt/learner/generation.hpp"
#include "kitt/learner/refinement.hpp"
#include "kitt/test/paths.hpp"
#include "synthetic.hpp"

namespace kitt::learner {
namespace {

// The paper's target moved as in its Fig. 3.
const Eigen::Vector3d kNewTarget(-0.5, 0.006, 0.027);
constexpr double kCorrectionStart = 3.0;

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}

// The executed reference, corrected by the human from kCorrectionStart on so that it ends at
// the new target (the correction builds up over 3 s).
Sequence correctedExecution(const Trajectory& executed) {
  Sequence s;
  s.x = executed.position;
  s.t = executed.t;
  const Eigen::Vector3d end = executed.position.col(executed.position.cols() - 1);
  for (Eigen::Index k = 0; k < s.x.cols(); ++k) {
    s.x.col(k) += smoothstep((s.t(k) - kCorrectionStart) / 3.0) * (kNewTarget - end);
  }
  return s;
}

double maxStep(const Matrix& x) {
  double m = 0.0;
  for (Eigen::Index k = 1; k < x.cols(); ++k) m = std::max(m, (x.col(k) - x.col(k - 1)).norm());
  return m;
}

class Generation : public ::testing::Test {
 protected:
  std::vector<Sequence> demos_ = test::pickPlaceDemos(5, 7);
  HmmModel model_ = fit(HmmConfig{}, demos_);
};

TEST_F(Generation, ReproducesTheDemonstrationsWithinTheMeasuredBound) {
  // learner/README.md: phase-gmr 2.6 mm RMSE, largest step 0.93 mm (mean demo 1.34 mm).
  const Trajectory tr = generate(model_, GenerationRequest{});
  const ReproductionError e = measureReproduction(tr, demos_);
  EXPECT_LT(e.rmse, 0.004);
  EXPECT_LT(e.end_error, 0.004);
  EXPECT_LT(e.max_step, 1.2 * e.mean_demo_max_step);
  EXPECT_NEAR(tr.t(tr.t.size() - 1), model_.duration, 0.01);
  EXPECT_NEAR(tr.sample_period, 0.01, 1e-15);
}

TEST_F(Generation, PlanarCurveToo) {
  const std::vector<Sequence> demos = test::sCurveDemos(5, 7);
  const HmmModel model = fit(HmmConfig{}, demos);
  const ReproductionError e = measureReproduction(generate(model, GenerationRequest{}), demos);
  EXPECT_LT(e.rmse, 0.007);
  EXPECT_LT(e.max_step, 1.2 * e.mean_demo_max_step);
}

TEST_F(Generation, EveryMethodRunsAndTheDefaultIsTheBest) {
  double best = 1e9;
  GenerationMethod best_method = GenerationMethod::kPaper;
  for (GenerationMethod m : allMethods()) {
    GenerationRequest request;
    request.method = m;
    const Trajectory tr = generate(model_, request);
    EXPECT_TRUE(tr.position.allFinite()) << methodName(m);
    const ReproductionError e = measureReproduction(tr, demos_);
    if (e.rmse < best) {
      best = e.rmse;
      best_method = m;
    }
    EXPECT_EQ(methodFromName(methodName(m)), m);
  }
  EXPECT_EQ(best_method, kDefaultGenerationMethod);
  EXPECT_FALSE(methodFromName("nonsense").has_value());
}

TEST_F(Generation, DurationPeriodAndSampleCountAreHonoured) {
  GenerationRequest request;
  request.duration = 5.0;
  request.sample_period = 0.001;
  const Trajectory tr = generate(model_, request);
  EXPECT_EQ(tr.t.size(), 5001);
  EXPECT_NEAR(tr.t(5000), 5.0, 1e-9);
  // The same path, faster: the end point does not depend on the duration.
  const Trajectory normal = generate(model_, GenerationRequest{});
  EXPECT_LT((tr.position.col(5000) - normal.position.col(normal.position.cols() - 1)).norm(),
            1e-9);
  // Velocities are the derivative of the positions.
  EXPECT_LT((tr.velocity.col(2500) -
             (tr.position.col(2501) - tr.position.col(2499)) / (2.0 * 0.001))
                .norm(),
            1e-12);
  request.num_samples = 7;
  EXPECT_EQ(generate(model_, request).t.size(), 7);
  request.num_samples = 0;
  request.sample_period = 0.0;
  EXPECT_THROW(generate(model_, request), core::ConfigError);
}

TEST_F(Generation, RefinementMovesTheEndTowardTheCorrectionAsEtaGrows) {
  const Trajectory reference = generate(model_, GenerationRequest{});
  const Sequence corrected = correctedExecution(reference);
  double previous = 1e9;
  for (double eta : {0.0, 0.2, 0.5, 0.8, 1.0}) {
    RefinementConfig config;
    config.eta = eta;
    const RefinementResult r = refine(model_, corrected, kCorrectionStart, config, &reference);
    const double d = (r.reference.position.col(r.reference.position.cols() - 1) - kNewTarget).norm();
    EXPECT_LT(d, previous) << "eta " << eta;
    previous = d;
    for (size_t k = 1; k < r.history.size(); ++k) {
      EXPECT_GE(r.history[k], r.history[k - 1] - 1e-9 * std::abs(r.history[k - 1]))
          << "eta " << eta << ", iteration " << k;
    }
    EXPECT_EQ(checkModel(r.model), "");
  }
  EXPECT_LT(previous, 0.025);  // eta = 1: about 20 mm of a 167 mm move after one update
}

TEST_F(Generation, ThreeRefinementsReachTheNewTarget) {
  Trajectory reference = generate(model_, GenerationRequest{});
  HmmModel model = model_;
  const double start = (reference.position.col(reference.position.cols() - 1) - kNewTarget).norm();
  for (int rep = 0; rep < 3; ++rep) {
    RefinementConfig config;
    const RefinementResult r =
        refine(model, correctedExecution(reference), kCorrectionStart, config, &reference);
    model = r.model;
    reference = r.reference;
    // No jump in the reference, also across the blend after the correction start.
    EXPECT_LT(maxStep(reference.position), 0.002) << "repetition " << rep;
  }
  const double end = (reference.position.col(reference.position.cols() - 1) - kNewTarget).norm();
  // learner/README.md: eta = 0.5 leaves 31.5 mm of 167 mm (19 %; (1 - eta)^3 = 12.5 % if the
  // end state moved linearly).
  EXPECT_GT(start, 0.15);
  EXPECT_LT(end, 0.2 * start);
}

TEST_F(Generation, TheMotionBeforeTheCorrectionStaysUnchanged) {
  const Trajectory reference = generate(model_, GenerationRequest{});
  RefinementConfig config;
  const RefinementResult r =
      refine(model_, correctedExecution(reference), kCorrectionStart, config, &reference);
  ASSERT_EQ(r.reference.position.cols(), reference.position.cols());
  double before = 0.0, after = 0.0;
  for (Eigen::Index k = 0; k < reference.position.cols(); ++k) {
    const double d = (r.reference.position.col(k) - reference.position.col(k)).norm();
    if (reference.t(k) < kCorrectionStart) {
      before = std::max(before, d);
    } else {
      after = std::max(after, d);
    }
  }
  EXPECT_LT(before, 1e-12);  // resampling rounding only
  EXPECT_GT(after, 0.05);
}

TEST_F(Generation, TheTrajectoryEndsAtTheDemonstrationsMeanEnd) {
  Vector mean_end = Vector::Zero(3);
  for (const Sequence& d : demos_) mean_end += d.x.col(d.x.cols() - 1) / static_cast<double>(demos_.size());
  for (GenerationMethod method : {GenerationMethod::kPhaseGmr, GenerationMethod::kPhaseForwardBackward,
                                  GenerationMethod::kSoft, GenerationMethod::kHard}) {
    GenerationRequest request;
    request.method = method;
    const Trajectory tr = generate(model_, request);
    EXPECT_LT((tr.position.col(tr.position.cols() - 1) - mean_end).norm(), 1e-12)
        << methodName(method);
    // The blend adds no jump: the largest step is the method's own (hard switching has jumps).
    HmmModel unanchored = model_;
    unanchored.end_mean.resize(0);
    EXPECT_LT(maxStep(tr.position), maxStep(generate(unanchored, request).position) + 2e-4)
        << methodName(method);
  }
  // Without an end point (models written before it existed) the regression's end stands.
  HmmModel old = model_;
  old.end_mean.resize(0);
  const Trajectory tr = generate(old, GenerationRequest{});
  EXPECT_GT((tr.position.col(tr.position.cols() - 1) - mean_end).norm(), 1e-6);
}

TEST_F(Generation, RefinedEndIsTheEtaWeightedEnd) {
  const Trajectory reference = generate(model_, GenerationRequest{});
  const Sequence corrected = correctedExecution(reference);
  RefinementConfig config;
  config.eta = 0.9;
  const RefinementResult r = refine(model_, corrected, kCorrectionStart, config, &reference);
  const Vector expected = 0.9 * corrected.x.col(corrected.x.cols() - 1) +
                          0.1 * reference.position.col(reference.position.cols() - 1);
  EXPECT_LT((r.reference.position.col(r.reference.position.cols() - 1) - expected).norm(), 1e-9);
}

TEST_F(Generation, RefinementRejectsBadInput) {
  const Trajectory reference = generate(model_, GenerationRequest{});
  Sequence corrected = correctedExecution(reference);
  RefinementConfig config;
  config.eta = 1.5;
  EXPECT_THROW(refine(model_, corrected, 1.0, config), core::ConfigError);
  config.eta = 0.5;
  corrected.x.conservativeResize(2, Eigen::NoChange);
  EXPECT_THROW(refine(model_, corrected, 1.0, config), core::ConfigError);
}

TEST_F(Generation, RefinementIsDeterministic) {
  const Trajectory reference = generate(model_, GenerationRequest{});
  const Sequence corrected = correctedExecution(reference);
  const RefinementResult a = refine(model_, corrected, kCorrectionStart, RefinementConfig{});
  const RefinementResult b = refine(model_, corrected, kCorrectionStart, RefinementConfig{});
  EXPECT_EQ((a.reference.position - b.reference.position).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.model.log_likelihood, b.model.log_likelihood);
}

}  // namespace
}  // namespace kitt::learner
