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
class PushedExecution {
 public:
  /// @p copies controllers with the same parameters, fed the same statuses; the first one drives
  /// the plant.
  PushedExecution(const core::KinematicModel& model, int copies)
      : plant_(model, startQ()), out_(static_cast<size_t>(copies)) {
    for (int i = 0; i < copies; ++i) controllers_.emplace_back(model, defaultParams(7));
    for (size_t i = 0; i < controllers_.size(); ++i) controllers_[i].step(plant_.status(), out_[i]);
    plant_.apply(out_[0].command);
    const core::Vector3 a = plant_.flange();
    const core::Vector3 e = plant_.point(4);
    kitt::primitive_t ns = testing::linePrimitive(e, e, 20.0, "link_4");
    const core::Vector3 end = model.bodyEndPoint(4);
    for (int i = 0; i < 3; ++i) ns.point_in_link[i] = end(i);
    for (Controller& c : controllers_) {
      setPrimitive(c, testing::linePrimitive(a, a + core::Vector3(0.05, 0.05, -0.05), 20.0));
      setPrimitive(c, ns);
      applyCommand(c, testing::command(kitt::teach_command_t::EXECUTE, 1));
    }
  }

  /// The status of step k: a push that rises and falls through fi and fs, alternating between the
  /// end effector and the elbow, so that every stack switch and transition is exercised.
  const core::RobotStatus& status(int64_t k) {
    const double f = 22.0 * std::abs(std::sin(static_cast<double>(k) * 0.0015));
    plant_.push((k / 3000) % 2 == 0 ? 7 : 4, core::Vector3(0.0, f, 0.2 * f));
    return plant_.status();
  }

  /// Step controller i on @p status; returns the wall time of the step, ns.
  double timedStep(size_t i, const core::RobotStatus& status) {
    const auto t0 = std::chrono::steady_clock::now();
    controllers_[i].step(status, out_[i]);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(out_[i].command.q.data());
    return std::chrono::duration<double, std::nano>(t1 - t0).count();
  }

  /// Whether controller i commanded exactly what controller 0 did.
  bool sameAsFirst(size_t i) const { return out_[i].command.q == out_[0].command.q; }

  /// Apply controller 0's command to the plant; restart an execution that ended.
  void finishStep() {
    plant_.apply(out_[0].command);
    for (Controller& c : controllers_) {
      if (c.mode() != Mode::kExecute) {
        applyCommand(c, testing::command(kitt::teach_command_t::EXECUTE, 1));
      }
    }
  }

 private:
  testing::FakePlant plant_;
  std::vector<Controller> controllers_;
  std::vector<ControllerOutput> out_;
};

void reportLatency(benchmark::State& state, std::vector<double>& ns_per_step) {
  if (ns_per_step.empty()) return;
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

// One step, timed one by one with the steady clock: what the host does to the step included.
void BM_ControllerStep(benchmark::State& state) {
  const core::KinematicModel model = lwr();
  PushedExecution run(model, 1);
  std::vector<double> ns_per_step;
  ns_per_step.reserve(1 << 22);
  int64_t k = 0;
  for (auto _ : state) {
    const core::RobotStatus& status = run.status(k);
    const double ns = run.timedStep(0, status);
    if (ns_per_step.size() < ns_per_step.capacity()) ns_per_step.push_back(ns);
    run.finishStep();
    ++k;
  }
  reportLatency(state, ns_per_step);
}
BENCHMARK(BM_ControllerStep)->MinTime(2.0);

// The step's own latency distribution, without the host's interruptions: three controllers in
// the same state take each status one after the other (their commands are checked to agree bit
// for bit), and each step counts the fastest of the three. A virtual machine interrupts a
// running thread for 10-20 us more than a thousand times a second (bench/README.md measures
// it); with a 3 us step that hits about 0.4 % of the steps, so BM_ControllerStep's p99.9 is the
// host's interruption, not the step. All three are hit in the same step with a probability of
// about 1e-7. Each controller's data is touched once per step, as in the 1 kHz loop.
void BM_ControllerStepOwn(benchmark::State& state) {
  const core::KinematicModel model = lwr();
  constexpr size_t kCopies = 3;
  PushedExecution run(model, kCopies);
  std::vector<double> ns_per_step;
  ns_per_step.reserve(1 << 22);
  int64_t k = 0;
  for (auto _ : state) {
    const core::RobotStatus& status = run.status(k);
    double fastest = run.timedStep(0, status);
    for (size_t i = 1; i < kCopies; ++i) fastest = std::min(fastest, run.timedStep(i, status));
    for (size_t i = 1; i < kCopies; ++i) {
      if (!run.sameAsFirst(i)) {
        state.SkipWithError("the copies of the controller disagree: the step is not deterministic");
        return;
      }
    }
    if (ns_per_step.size() < ns_per_step.capacity()) ns_per_step.push_back(fastest);
    run.finishStep();
    ++k;
  }
  reportLatency(state, ns_per_step);
}
BENCHMARK(BM_ControllerStepOwn)->MinTime(2.0);

// The host's interruptions as a thread running alone sees them: consecutive steady-clock reads
// for the benchmark's time, counting the gaps over 5 us (per second) and the share of time they
// take. Explains BM_ControllerStep's tail; nothing of kitt runs here.
void BM_HostInterruptions(benchmark::State& state) {
  int64_t gaps = 0;
  double gap_ns = 0.0;
  double total_ns = 0.0;
  for (auto _ : state) {
    auto prev = std::chrono::steady_clock::now();
    const auto start = prev;
    for (int i = 0; i < 1'000'000; ++i) {
      const auto t = std::chrono::steady_clock::now();
      const double d = std::chrono::duration<double, std::nano>(t - prev).count();
      if (d > 5000.0) {
        ++gaps;
        gap_ns += d;
      }
      prev = t;
    }
    total_ns += std::chrono::duration<double, std::nano>(prev - start).count();
  }
  state.counters["gaps_per_s"] = static_cast<double>(gaps) / (total_ns * 1e-9);
  state.counters["mean_gap_us"] = gaps > 0 ? gap_ns / static_cast<double>(gaps) * 1e-3 : 0.0;
  state.counters["share_lost"] = gap_ns / total_ns;
}
BENCHMARK(BM_HostInterruptions)->MinTime(2.0);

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
