// kitt-controller on the LWR 4+: one full step (forward kinematics at the commanded and measured
// configurations, force estimate with contact-link search, the IK of all stacks including the
// null-space primitive, TTC, limits), and its parts. The full step also reports its per-step
// latency distribution (median, p99.9, max, in µs) and the ratio of the median to the 1 ms FRI
// cycle, measured step by step with the steady clock over the benchmark's iterations.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "kitt/test/fake_plant.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_codec.hpp"
#include "kitt/controller/force_estimation.hpp"
#include "kitt/controller/prioritized_ik.hpp"
#include "kitt/controller/ttc.hpp"

namespace kitt::controller {
namespace {

core::KinematicModel lwr() {
  return core::KinematicModel::fromUrdfFile(std::string(KITT_SOURCE_DIR) + "/robots/lwr4plus.urdf",
                                            "link_0", "link_7");
}

Eigen::VectorXd startQ() {
  Eigen::VectorXd q(7);
  q << 0.2, 0.8, 0.15, -1.5, 0.1, 0.75, 0.05;
  return q;
}

// The worst regular case: executing with a null-space primitive while a human pushes (the force
// estimate searches candidates, every stack is solved, the weights are in transition).
void BM_ControllerStep(benchmark::State& state) {
  const core::KinematicModel model = lwr();
  Controller controller(model, defaultParams(7));
  testing::FakePlant plant(model, startQ());
  ControllerOutput out;
  controller.step(plant.status(), out);
  plant.apply(out.command);
  const core::Vector3 a = plant.flange();
  const core::Vector3 e = plant.point(4);
  setPrimitive(controller, testing::linePrimitive(a, a + core::Vector3(0.05, 0.05, -0.05), 20.0));
  kitt::primitive_t ns = testing::linePrimitive(e, e, 20.0, "link_4");
  const core::Vector3 end = model.bodyEndPoint(4);
  for (int i = 0; i < 3; ++i) ns.point_in_link[i] = end(i);
  setPrimitive(controller, ns);
  applyCommand(controller, testing::command(kitt::teach_command_t::EXECUTE, 1));
  std::vector<double> ns_per_step;
  ns_per_step.reserve(1 << 22);
  int64_t k = 0;
  for (auto _ : state) {
    // A push that rises and falls through fi and fs, alternating between the end effector and
    // the elbow: every stack switch and transition is exercised.
    const double f = 22.0 * std::abs(std::sin(static_cast<double>(k) * 0.0015));
    plant.push((k / 3000) % 2 == 0 ? 7 : 4, core::Vector3(0.0, f, 0.2 * f));
    const core::RobotStatus& status = plant.status();
    const auto t0 = std::chrono::steady_clock::now();
    controller.step(status, out);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(out.command.q.data());
    plant.apply(out.command);
    if (ns_per_step.size() < ns_per_step.capacity()) {
      ns_per_step.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    }
    if (controller.mode() != Mode::kExecute) {
      applyCommand(controller, testing::command(kitt::teach_command_t::EXECUTE, 1));
    }
    ++k;
  }
  if (!ns_per_step.empty()) {
    std::sort(ns_per_step.begin(), ns_per_step.end());
    auto at = [&](double q) {
      return ns_per_step[std::min(ns_per_step.size() - 1,
                                  static_cast<size_t>(q * static_cast<double>(ns_per_step.size())))];
    };
    state.counters["median_us"] = at(0.5) * 1e-3;
    state.counters["p99_us"] = at(0.99) * 1e-3;
    state.counters["p999_us"] = at(0.999) * 1e-3;
    state.counters["max_us"] = ns_per_step.back() * 1e-3;
    state.counters["median_over_1ms"] = at(0.5) * 1e-6;
    state.counters["p999_over_1ms"] = at(0.999) * 1e-6;
  }
}
BENCHMARK(BM_ControllerStep)->MinTime(2.0);

void BM_TtcStep(benchmark::State& state) {
  TaskTransition ttc(3, TtcParams{}, 0);
  int k = 0;
  for (auto _ : state) {
    ttc.step((k++ / 500) % 3, 1e-3);
    benchmark::DoNotOptimize(ttc.weights().data());
  }
}
BENCHMARK(BM_TtcStep);

// The three stacks of one step as solveStacks() solves them: [Tee, Tns] + [Tee, Tic] (shared
// first level) + [Tic, Tee], each stack's last level without its unused projector update.
void BM_AllStacksIk(benchmark::State& state) {
  const core::KinematicModel model = lwr();
  core::KinematicData data(model);
  core::forwardKinematics(model, data, startQ());
  core::Jacobian6 J6;
  core::tipJacobian(model, data, J6);
  core::Jacobian3 J3;
  core::pointPositionJacobian(model, data, 4, model.bodyEndPoint(4), J3);
  const TaskJacobian J_ee = J6;
  const TaskJacobian J_ic = J3;
  TaskVector x_ee = TaskVector::Constant(6, 0.01);
  TaskVector x_ic = TaskVector::Constant(3, 0.02);
  StackSolver s0(7, 0.02), s1(7, 0.02), s2(7, 0.02);
  for (auto _ : state) {
    s0.reset();
    s0.addLevel(J_ee, x_ee);
    s1 = s0;
    s1.addLastLevel(J_ic, x_ic);
    s0.addLastLevel(J_ic, x_ic);
    s2.reset();
    s2.addLevel(J_ic, x_ic);
    s2.addLastLevel(J_ee, x_ee);
    benchmark::DoNotOptimize(s2.qdot().data());
  }
}
BENCHMARK(BM_AllStacksIk);

void BM_ForceEstimate(benchmark::State& state) {
  const core::KinematicModel model = lwr();
  core::KinematicData data(model);
  core::forwardKinematics(model, data, startQ());
  core::Jacobian3 J;
  core::pointPositionJacobian(model, data, 7, model.bodyEndPoint(7), J);
  const Eigen::VectorXd tau = J.transpose() * core::Vector3(3.0, -12.0, 5.0);
  ForceEstimator estimator(model);
  ForceEstimationParams params;
  params.torque_threshold = defaultTorqueThresholds(7);
  ContactEstimate c;
  for (auto _ : state) {
    estimator.estimate(model, data, tau, params, c);
    benchmark::DoNotOptimize(c.f_W.data());
  }
}
BENCHMARK(BM_ForceEstimate);

}  // namespace
}  // namespace kitt::controller

BENCHMARK_MAIN();
