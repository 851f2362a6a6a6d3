// Raw refinement (no splice, no end anchor: the refined model's own generation is the
// reference) against its goal, and the detection of the correction start. learner/README.md
// has the measured numbers behind every bound.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "kitt/core/check.hpp"
#include "kitt/learner/demonstration.hpp"
#include "kitt/learner/generation.hpp"
#include "kitt/learner/refinement.hpp"
#include "kitt/test/paths.hpp"
#include "synthetic.hpp"

namespace kitt::learner {
namespace {

// The paper's target moved as in its Fig. 3.
const Eigen::Vector3d kNewTarget(-0.5, 0.006, 0.027);

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}

// A primitive, the human's correction of its execution (from start on, building up over ramp
// seconds, to kNewTarget) and what the execution adds before it (tracking lag and noise).
struct Scenario {
  HmmModel model;
  double start = 0.0;
  double ramp = 0.0;
  double lag = 0.0;
  double noise = 0.0;
};

Sequence correctedExecution(const Trajectory& executed, const Scenario& s) {
  Sequence c;
  c.x = executed.position;
  c.t = executed.t;
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  const Eigen::Vector3d end = executed.position.col(executed.position.cols() - 1);
  for (Eigen::Index k = 0; k < c.x.cols(); ++k) {
    if (s.lag > 0.0) c.x.col(k) = interpolate(executed.t, executed.position, executed.t(k) - s.lag);
    for (Eigen::Index d = 0; d < c.x.rows(); ++d) c.x(d, k) += s.noise * noise(rng);
    c.x.col(k) += smoothstep((c.t(k) - s.start) / s.ramp) * (kNewTarget - end);
  }
  return c;
}

HmmConfig primitiveConfig() {
  HmmConfig c;
  c.end_in_last_state = true;  // as kitt-learner and kitt-learn fit
  return c;
}

// The synthetic 10 s pick-and-place, corrected from 3 s on over 3 s.
Scenario synthetic() { return {fit(primitiveConfig(), test::pickPlaceDemos(5, 7)), 3.0, 3.0}; }

// The recorded-style 3 s demonstrations of tests/data/learner, corrected from 1 s on over 1 s.
Scenario recorded() {
  std::vector<Sequence> seqs;
  for (int i = 1; i <= 5; ++i) {
    seqs.push_back(toSequence(readDemonstrationCsv(kitt::test::sourcePath(
        "tests/data/learner/pick_place_" + std::to_string(i) + ".csv"))));
  }
  return {fit(primitiveConfig(), seqs), 1.0, 1.0};
}

struct Outcome {
  /// Largest move of the reference before the correction start, m.
  double before = 0.0;
  /// |move of the end - eta gap| / (eta |gap|).
  double end_error = 0.0;
  double gap = 0.0;
  double start = 0.0;
  RefinementResult result;
};

// One refinement of the scenario's primitive (reference = its generation), the start detected.
Outcome refineOnce(const Scenario& s, const RefinementConfig& config) {
  const Trajectory reference = generate(s.model, GenerationRequest{});
  const Sequence corrected = correctedExecution(reference, s);
  Outcome o;
  o.start = detectCorrectionStart(s.model, corrected, config.method, nullptr);
  o.result = refine(s.model, corrected, o.start, config, &reference);
  const Matrix& x = o.result.reference.position;
  EXPECT_EQ(x.cols(), reference.position.cols());
  for (Eigen::Index k = 0; k < x.cols(); ++k) {
    if (reference.t(k) < s.start) {
      o.before = std::max(o.before, (x.col(k) - reference.position.col(k)).norm());
    }
  }
  const Eigen::Index n = x.cols() - 1;
  const Vector gap = corrected.x.col(n) - reference.position.col(n);
  const Vector move = x.col(n) - reference.position.col(n);
  o.gap = gap.norm();
  o.end_error = (move - config.eta * gap).norm() / (config.eta * gap.norm());
  return o;
}

RefinementConfig rawConfig(double eta) {
  RefinementConfig c;
  c.raw = true;
  c.eta = eta;
  return c;
}

// The goal of the raw path: the motion before the correction moves <= 2 mm, one refinement
// with eta moves the end by eta of the gap +- 20 %. Bounds on the part before the correction:
// about twice the measured value (learner/README.md, raw refinement), at most the goal's 2 mm.
TEST(RawRefinement, KeepsTheMotionBeforeTheCorrectionAndMovesTheEndByEta) {
  struct Case {
    const char* name;
    Scenario scenario;
    double eta;
    double before_bound;
  };
  const Scenario syn = synthetic(), rec = recorded();
  Scenario fast = syn;
  fast.ramp = 1.0;       // the correction builds up in 1 s
  Scenario lagged = syn;
  lagged.lag = 0.01;     // the execution trails the reference by 10 ms
  lagged.noise = 3e-4;   // and has 0.3 mm of noise per axis
  const Case cases[] = {
      // measured (detected start 3.26 s): 0.026, 0.065, 0.118 mm
      {"synthetic", syn, 0.2, 0.06e-3}, {"synthetic", syn, 0.5, 0.13e-3}, {"synthetic", syn, 0.9, 0.24e-3},
      // measured (detected start 1.08 s): 0.006, 0.015, 0.027 mm
      {"recorded", rec, 0.2, 0.015e-3}, {"recorded", rec, 0.5, 0.03e-3}, {"recorded", rec, 0.9, 0.06e-3},
      // measured (detected start 3.24 s): 0.026, 0.065, 0.117 mm
      {"lagged", lagged, 0.2, 0.06e-3}, {"lagged", lagged, 0.5, 0.13e-3}, {"lagged", lagged, 0.9, 0.24e-3},
      // measured (detected start 3.08 s): 0.276, 0.691, 1.244 mm; the last at the goal's 2 mm
      {"fast", fast, 0.2, 0.55e-3}, {"fast", fast, 0.5, 1.4e-3}, {"fast", fast, 0.9, 2e-3},
  };
  for (const Case& c : cases) {
    const Outcome o = refineOnce(c.scenario, rawConfig(c.eta));
    EXPECT_LE(o.before, c.before_bound) << c.name << ", eta " << c.eta;
    EXPECT_LE(o.end_error, 0.2) << c.name << ", eta " << c.eta;  // goal; measured <= 0.012
    EXPECT_GT(o.gap, 0.1) << c.name;
    EXPECT_EQ(checkModel(o.result.model), "") << c.name << ", eta " << c.eta;
    // The reference is the refined model's own generation (no splice, no anchor).
    GenerationRequest request;
    request.num_samples = static_cast<int>(o.result.reference.t.size());
    request.duration = o.result.reference.t(request.num_samples - 1);
    EXPECT_EQ((generate(o.result.model, request).position - o.result.reference.position)
                  .cwiseAbs()
                  .maxCoeff(),
              0.0)
        << c.name;
  }
}

// Repeated raw refinements approach the target as the forgetting factor says: the gap left
// after n refinements is (1 - eta)^n of the first (measured: 12.59 % for eta 0.5, n = 3; bound:
// the goal's +- 20 %), and the motion before the correction stays (measured 0.154 mm).
TEST(RawRefinement, ThreeRefinementsLeaveOneMinusEtaCubedOfTheGap) {
  const Scenario s = synthetic();
  HmmModel model = s.model;
  Trajectory reference = generate(model, GenerationRequest{});
  const Trajectory first = reference;
  const Eigen::Index n = reference.position.cols() - 1;
  const double start_gap = (reference.position.col(n) - kNewTarget).norm();
  const RefinementConfig config = rawConfig(0.5);
  for (int rep = 0; rep < 3; ++rep) {
    Scenario current = s;
    current.model = model;
    const Sequence corrected = correctedExecution(reference, current);
    const RefinementResult r = refine(model, corrected, s.start, config, &reference);
    model = r.model;
    reference = r.reference;
  }
  const double gap = (reference.position.col(n) - kNewTarget).norm();
  EXPECT_NEAR(gap / start_gap, 0.125, 0.025);
  double before = 0.0;
  for (Eigen::Index k = 0; k < reference.position.cols() && first.t(k) < s.start; ++k) {
    before = std::max(before, (reference.position.col(k) - first.position.col(k)).norm());
  }
  EXPECT_LT(before, 0.3e-3);
}

// The rule of correctionStart(): the deviation stays above 3 mm for 0.2 s; the start is the
// last sample before that with a deviation <= 1 mm. The smoothstep correction from 3 s reaches
// 1 mm at 3.26 s (synthetic; 1.08 s for the recorded one from 1 s; 3.24 s when the execution
// trails by 10 ms with 0.3 mm noise). Bound: 0.2 of the ramp after the true start (measured
// 0.087 of it).
TEST(CorrectionStart, IsWhereTheExecutionLeavesTheReference) {
  const Scenario syn = synthetic(), rec = recorded();
  Scenario lagged = syn;
  lagged.lag = 0.01;
  lagged.noise = 3e-4;
  for (const Scenario* s : {&syn, &rec, static_cast<const Scenario*>(&lagged)}) {
    const Trajectory reference = generate(s->model, GenerationRequest{});
    const Sequence corrected = correctedExecution(reference, *s);
    const double start = detectCorrectionStart(s->model, corrected, kDefaultGenerationMethod, nullptr);
    EXPECT_GE(start, s->start) << "true start " << s->start;
    EXPECT_LE(start, s->start + 0.2 * s->ramp) << "true start " << s->start;
    // The start is the last sample within 1 mm before the departure.
    const auto k = static_cast<Eigen::Index>(std::lround(start / 0.01));
    ASSERT_NEAR(reference.t(k), start, 1e-9);
    EXPECT_LE((corrected.x.col(k) - reference.position.col(k)).norm(), 1e-3);
    EXPECT_GT((corrected.x.col(k + 1) - reference.position.col(k + 1)).norm(), 1e-3);
    // Nothing taught: never leaves.
    Scenario none = *s;
    none.ramp = 1.0;
    none.start = 1e9;
    EXPECT_EQ(detectCorrectionStart(s->model, correctedExecution(reference, none),
                                    kDefaultGenerationMethod, nullptr),
              -1.0);
  }
  // A 10 cm excursion shorter than the window is not a correction; a held one is.
  const Trajectory reference = generate(syn.model, GenerationRequest{});
  Sequence bump{reference.position, reference.t, 1.0};
  for (Eigen::Index k = 400; k < 415; ++k) bump.x(1, k) += 0.1;  // 0.15 s
  EXPECT_EQ(correctionStart(reference.position, bump), -1.0);
  for (Eigen::Index k = 415; k < 430; ++k) bump.x(1, k) += 0.1;  // 0.3 s
  EXPECT_NEAR(correctionStart(reference.position, bump), reference.t(399), 1e-12);
}

TEST(CorrectionStart, BadSettingsNameFieldValueAndLimit) {
  const Scenario s = synthetic();
  const Trajectory reference = generate(s.model, GenerationRequest{});
  const Sequence corrected{reference.position, reference.t, 1.0};
  const auto message = [&](const CorrectionDetection& d) {
    try {
      correctionStart(reference.position, corrected, d);
    } catch (const core::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CorrectionDetection d;
  d.threshold = 0.0;
  EXPECT_NE(message(d).find("threshold = 0.000000, expected > 0"), std::string::npos) << message(d);
  d = CorrectionDetection{};
  d.window = std::nan("");
  EXPECT_NE(message(d).find("window = nan, expected >= 0"), std::string::npos) << message(d);
  d = CorrectionDetection{};
  d.onset = 0.01;
  EXPECT_NE(message(d).find("onset = 0.010000, expected 0..threshold"), std::string::npos)
      << message(d);
  const Matrix shorter = reference.position.leftCols(10);
  EXPECT_THROW(correctionStart(shorter, corrected), core::ConfigError);
  // Raw refinement needs a phase generation method.
  RefinementConfig config = rawConfig(0.5);
  config.method = GenerationMethod::kSoft;
  EXPECT_THROW(refine(s.model, corrected, 1.0, config, &reference), core::ConfigError);
  config = rawConfig(0.5);
  config.raw_before_weight = 0.5;
  try {
    refine(s.model, corrected, 1.0, config, &reference);
    ADD_FAILURE() << "raw_before_weight 0.5 accepted";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("raw_before_weight = 0.500000, expected >= 1"),
              std::string::npos)
        << e.what();
  }
}

// The engineered path (default) is not changed by the raw option's existence: it still splices
// and anchors (the session and replay tests depend on it bit for bit).
TEST(RawRefinement, TheDefaultIsTheEngineeredPath) {
  EXPECT_FALSE(RefinementConfig{}.raw);
  const Scenario s = synthetic();
  const Trajectory reference = generate(s.model, GenerationRequest{});
  const Sequence corrected = correctedExecution(reference, s);
  const RefinementResult engineered = refine(s.model, corrected, s.start, RefinementConfig{}, &reference);
  const RefinementResult raw = refine(s.model, corrected, s.start, rawConfig(0.5), &reference);
  const Eigen::Index n = reference.position.cols() - 1;
  EXPECT_LT((engineered.reference.position.col(n) -
             (0.5 * corrected.x.col(n) + 0.5 * reference.position.col(n)))
                .norm(),
            1e-9);
  EXPECT_GT((engineered.reference.position - raw.reference.position).cwiseAbs().maxCoeff(), 1e-4);
}

}  // namespace
}  // namespace kitt::learner

