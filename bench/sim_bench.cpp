// Real-time factor of kitt-sim: the bare simulator step, the node unpaced (rate 0, no
// controller; what `kitt-sim --rate 0` does), and the node in lockstep with a trivial commander
// in the same process over memq://. The counter "rtf" is simulated seconds per wall second.

#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "kitt/core/channels.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/lwr_command_t.hpp"
#include "kitt/lwr_status_t.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim/simulator.hpp"

namespace {

using kitt::core::JointVector;

kitt::core::KinematicModel lwr() {
  return kitt::core::KinematicModel::fromUrdfFile(
      std::string(KITT_SOURCE_DIR) + "/robots/lwr4plus.urdf", "link_0", "link_7");
}

JointVector home() {
  JointVector q(7);
  q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  return q;
}

void setRtf(benchmark::State& state, double dt) {
  state.counters["rtf"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * dt, benchmark::Counter::kIsRate);
}

// Simulator::step alone, holding the start pose (position servo, observer on).
void BM_SimulatorStep(benchmark::State& state) {
  kitt::sim::Simulator sim(lwr(), home());
  const kitt::sim::SimInput in;
  for (auto _ : state) benchmark::DoNotOptimize(sim.step(in));
  setRtf(state, sim.params().dt);
}
BENCHMARK(BM_SimulatorStep);

// Simulator::step in torque mode with a command and an active push (the heaviest step).
void BM_SimulatorStepTorqueWithPush(benchmark::State& state) {
  kitt::sim::SimParams p;
  p.mode = kitt::sim::ControlMode::kTorque;
  p.start_guard = 0.0;
  kitt::sim::Simulator sim(lwr(), home(), p);
  kitt::sim::SimInput in;
  in.has_command = true;
  in.command.resize(7);
  in.command.has_torque = true;
  sim.makePush("link_4", kitt::core::Vector3::Zero(), kitt::core::Vector3(0, 5, 0), 1e6,
               in.pushes[0]);
  in.num_pushes = 1;
  sim.step(in);
  in.num_pushes = 0;
  for (auto _ : state) {
    in.command.utime = sim.utime();
    benchmark::DoNotOptimize(sim.step(in));
  }
  setRtf(state, p.dt);
}
BENCHMARK(BM_SimulatorStepTorqueWithPush);

// The node unpaced with no controller: step + encode + publish LWR_STATUS (and the 100 Hz /
// 10 Hz messages) on memq://, as `kitt-sim --rate 0` does.
void BM_SimNodeUnpaced(benchmark::State& state) {
  lcm::LCM lcm("memq://");
  kitt::sim::Simulator sim(lwr(), home());
  kitt::sim::SimNodeConfig cfg;
  cfg.rate = 0.0;
  kitt::sim::SimNode node(lcm, sim, cfg);
  for (auto _ : state) node.spinOnce(0);
  setRtf(state, sim.params().dt);
}
BENCHMARK(BM_SimNodeUnpaced);

// A trivial commander: answers each status with the measured position.
class EchoCommander {
 public:
  explicit EchoCommander(lcm::LCM& lcm) : lcm_(lcm) {
    lcm_.subscribe(kitt::channels::kLwrStatus, &EchoCommander::onStatus, this);
  }

 private:
  void onStatus(const lcm::ReceiveBuffer* rbuf, const std::string& /*channel*/) {
    if (status_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) return;
    cmd_.utime = status_.utime;
    cmd_.num_joints = status_.num_joints;
    cmd_.joint_position = status_.joint_position_measured;
    cmd_.num_torques = 0;
    lcm_.publish(kitt::channels::kLwrCommand, &cmd_);
  }
  lcm::LCM& lcm_;
  kitt::lwr_status_t status_;
  kitt::lwr_command_t cmd_;
};

// Lockstep with the commander in the same process (one memq:// instance).
void BM_SimNodeLockstepWithCommander(benchmark::State& state) {
  lcm::LCM lcm("memq://");
  kitt::sim::Simulator sim(lwr(), home());
  kitt::sim::SimNodeConfig cfg;
  cfg.lockstep = true;
  kitt::sim::SimNode node(lcm, sim, cfg);
  EchoCommander commander(lcm);
  node.spinOnce(0);
  int64_t t0 = sim.utime();
  for (auto _ : state) {
    const int64_t target = sim.utime() + 1000;
    while (sim.utime() < target) node.spinOnce(10);
  }
  state.counters["rtf"] = benchmark::Counter(static_cast<double>(sim.utime() - t0) * 1e-6,
                                             benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimNodeLockstepWithCommander);

}  // namespace

BENCHMARK_MAIN();
