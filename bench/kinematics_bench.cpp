// Kinematics of the LWR 4+: forward kinematics, tip Jacobian, contact-point Jacobian.

#include <benchmark/benchmark.h>

#include <string>

#include "kitt/core/kinematics.hpp"
#include "lwr_fixture.hpp"

namespace kitt::core {
namespace {

KinematicModel lwr() { return bench::lwrModel(); }

std::vector<Eigen::VectorXd> configurations(const KinematicModel& model, int count) {
  return bench::randomConfigurations(model, count);
}

void BM_ForwardKinematics(benchmark::State& state) {
  const KinematicModel model = lwr();
  KinematicData data(model);
  const auto qs = configurations(model, 64);
  size_t i = 0;
  for (auto _ : state) {
    forwardKinematics(model, data, qs[i++ % qs.size()]);
    benchmark::DoNotOptimize(data.X_WB.back());
  }
}
BENCHMARK(BM_ForwardKinematics);

void BM_TipJacobian(benchmark::State& state) {
  const KinematicModel model = lwr();
  KinematicData data(model);
  forwardKinematics(model, data, configurations(model, 1)[0]);
  Jacobian6 J;
  for (auto _ : state) {
    tipJacobian(model, data, J);
    benchmark::DoNotOptimize(J.data());
  }
}
BENCHMARK(BM_TipJacobian);

void BM_ForwardKinematicsAndTipJacobian(benchmark::State& state) {
  const KinematicModel model = lwr();
  KinematicData data(model);
  const auto qs = configurations(model, 64);
  Jacobian6 J;
  size_t i = 0;
  for (auto _ : state) {
    forwardKinematics(model, data, qs[i++ % qs.size()]);
    tipJacobian(model, data, J);
    benchmark::DoNotOptimize(J.data());
  }
}
BENCHMARK(BM_ForwardKinematicsAndTipJacobian);

void BM_ContactPointJacobian(benchmark::State& state) {
  // The force estimator's Jacobian: a point at the end of link 4 (the elbow).
  const KinematicModel model = lwr();
  KinematicData data(model);
  forwardKinematics(model, data, configurations(model, 1)[0]);
  const Vector3 p = model.bodyEndPoint(4);
  Jacobian6 J;
  for (auto _ : state) {
    pointJacobian(model, data, 4, p, J);
    benchmark::DoNotOptimize(J.data());
  }
}
BENCHMARK(BM_ContactPointJacobian);

}  // namespace
}  // namespace kitt::core

BENCHMARK_MAIN();
