// Learner timings (issue 5 targets on the project machine: fit <= 20 ms, refinement <= 10 ms,
// generation <= 1 ms). Medians over repetitions are what learner/README.md reports.

#include <benchmark/benchmark.h>

#include <algorithm>

#include "kitt/learner/generation.hpp"
#include "kitt/learner/hmm.hpp"
#include "kitt/learner/refinement.hpp"
#include "synthetic.hpp"

namespace {

using namespace kitt::learner;

const std::vector<Sequence>& demos() {
  static const std::vector<Sequence> d = test::pickPlaceDemos(5, 7, 1000);
  return d;
}

const HmmModel& model() {
  static const HmmModel m = fit(HmmConfig{}, demos());
  return m;
}

// The reference pushed toward a new target from 3 s on, as in the paper's Fig. 3.
Sequence corrected(const Trajectory& reference) {
  Sequence s;
  s.x = reference.position;
  s.t = reference.t;
  const Eigen::Vector3d target(-0.5, 0.006, 0.027);
  const Eigen::Vector3d end = reference.position.col(reference.position.cols() - 1);
  for (Eigen::Index k = 0; k < s.x.cols(); ++k) {
    const double u = std::clamp((s.t(k) - 3.0) / 3.0, 0.0, 1.0);
    s.x.col(k) += u * u * u * (10.0 - 15.0 * u + 6.0 * u * u) * (target - end);
  }
  return s;
}

void BM_LearnerFit5x1000x3(benchmark::State& state) {
  HmmConfig config;
  int iterations = 0;
  for (auto _ : state) {
    HmmModel m = fit(config, demos());
    iterations = m.iterations;
    benchmark::DoNotOptimize(m.log_likelihood);
  }
  state.counters["em_iterations"] = iterations;
}
BENCHMARK(BM_LearnerFit5x1000x3)->Unit(benchmark::kMillisecond)->Repetitions(10)
    ->ReportAggregatesOnly(true);

void BM_LearnerRefine(benchmark::State& state) {
  const Trajectory reference = generate(model(), GenerationRequest{});
  const Sequence s = corrected(reference);
  RefinementConfig config;
  int iterations = 0;
  for (auto _ : state) {
    RefinementResult r = refine(model(), s, 3.0, config, &reference);
    iterations = r.model.iterations;
    benchmark::DoNotOptimize(r.model.log_likelihood);
  }
  state.counters["em_iterations"] = iterations;
}
BENCHMARK(BM_LearnerRefine)->Unit(benchmark::kMillisecond)->Repetitions(10)
    ->ReportAggregatesOnly(true);

void BM_LearnerGenerate(benchmark::State& state) {
  GenerationRequest request;
  request.sample_period = 0.01;
  for (auto _ : state) {
    Trajectory t = generate(model(), request);
    benchmark::DoNotOptimize(t.position.data());
  }
}
BENCHMARK(BM_LearnerGenerate)->Unit(benchmark::kMillisecond)->Repetitions(10)
    ->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
