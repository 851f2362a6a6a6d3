// Real-time factor of kitt-sim: the bare simulator step, the node unpaced (rate 0, no
// controller; what `kitt-sim --rate 0` does), and the node in lockstep with a trivial commander
// and with kitt-controller's node in the same process over memq://. The counter "rtf" is
// simulated seconds per wall second. Every benchmark runs with both engines: argument 0 = the
// reduced engine (the default), 1 = ODE (the engine before issue 19).

#include <benchmark/benchmark.h>

#include <chrono>
#include <string>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include "kitt/core/channels.hpp"
#include "kitt/core/kinematics.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params.hpp"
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

kitt::sim::SimParams paramsFor(benchmark::State& state) {
  kitt::sim::SimParams p;
  p.engine = state.range(0) == 1 ? kitt::sim::Engine::kOde : kitt::sim::Engine::kReduced;
  state.counters["engine_ode"] = static_cast<double>(state.range(0));
  return p;
}

void setRtf(benchmark::State& state, double dt) {
  state.counters["rtf"] =
      benchmark::Counter(static_cast<double>(state.iterations()) * dt, benchmark::Counter::kIsRate);
}

// Simulator::step alone, holding the start pose (position servo, observer on).
void BM_SimulatorStep(benchmark::State& state) {
  kitt::sim::Simulator sim(lwr(), home(), paramsFor(state));
  const kitt::sim::SimInput in;
  for (auto _ : state) benchmark::DoNotOptimize(sim.step(in));
  setRtf(state, sim.params().dt);
}
BENCHMARK(BM_SimulatorStep)->Arg(0)->Arg(1);

// Simulator::step in torque mode with a command and an active push (the heaviest step).
void BM_SimulatorStepTorqueWithPush(benchmark::State& state) {
  kitt::sim::SimParams p = paramsFor(state);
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
BENCHMARK(BM_SimulatorStepTorqueWithPush)->Arg(0)->Arg(1);

// The node unpaced with no controller: step + encode + publish LWR_STATUS (and the 100 Hz /
// 10 Hz messages) on memq://, as `kitt-sim --rate 0` does.
void BM_SimNodeUnpaced(benchmark::State& state) {
  lcm::LCM lcm("memq://");
  kitt::sim::Simulator sim(lwr(), home(), paramsFor(state));
  kitt::sim::SimNodeConfig cfg;
  cfg.rate = 0.0;
  kitt::sim::SimNode node(lcm, sim, cfg);
  for (auto _ : state) node.spinOnce(0);
  setRtf(state, sim.params().dt);
}
BENCHMARK(BM_SimNodeUnpaced)->Arg(0)->Arg(1);

// The whole process: `kitt-sim --lcm-url memq:// --rate 0 --duration 30` (start-up, the robot
// and scenario files, 30 s of simulated time, exit), wall time per run; rtf = 30 s / wall.
void BM_SimProcessUnpaced(benchmark::State& state) {
  const std::string engine = state.range(0) == 1 ? "ode" : "reduced";
  state.counters["engine_ode"] = static_cast<double>(state.range(0));
  constexpr double kSimulated = 30.0;
  std::vector<std::string> args = {KITT_SIM_EXE, "--lcm-url",  "memq://", "--rate", "0",
                                   "--duration", "30",        "--engine", engine};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&files, 2, "/dev/null", O_WRONLY, 0);
  double wall = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    pid_t pid = 0;
    int status = 0;
    if (posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ) != 0 ||
        waitpid(pid, &status, 0) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      state.SkipWithError("kitt-sim did not run to its end");
      break;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.SetIterationTime(s);
    wall += s;
  }
  posix_spawn_file_actions_destroy(&files);
  if (wall > 0.0) {
    state.counters["rtf"] = kSimulated * static_cast<double>(state.iterations()) / wall;
  }
}
BENCHMARK(BM_SimProcessUnpaced)->Arg(0)->Arg(1)->Iterations(3)->UseManualTime();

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
  kitt::sim::Simulator sim(lwr(), home(), paramsFor(state));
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
BENCHMARK(BM_SimNodeLockstepWithCommander)->Arg(0)->Arg(1);

// Lockstep with kitt-controller's node in the same process (one memq:// instance), the
// controller in teach mode: every status is answered by a full controller step (kinematics,
// force estimate, the teach stack) and TTC_STATUS is published, as in a teaching session.
void BM_SimNodeLockstepWithController(benchmark::State& state) {
  lcm::LCM lcm("memq://");
  const kitt::core::KinematicModel model = lwr();
  kitt::sim::Simulator sim(model, home(), paramsFor(state));
  kitt::sim::SimNodeConfig cfg;
  cfg.lockstep = true;
  kitt::sim::SimNode node(lcm, sim, cfg);
  kitt::controller::Controller controller(model, kitt::controller::defaultParams(7));
  kitt::controller::ControllerNode controller_node(lcm, controller);
  node.spinOnce(0);
  // Past the start guard, so the sim takes the controller's commands.
  while (sim.utime() < 300'000) node.spinOnce(10);
  kitt::controller::TeachCommand teach;
  teach.kind = kitt::controller::CommandKind::kTeach;
  teach.sequence = 1;
  std::string reason;
  controller.applyCommand(teach, &reason);
  if (controller.mode() != kitt::controller::Mode::kTeach) {
    state.SkipWithError(("the controller did not enter teach mode: " + reason).c_str());
    return;
  }
  const int64_t t0 = sim.utime();
  for (auto _ : state) {
    const int64_t target = sim.utime() + 1000;
    while (sim.utime() < target) node.spinOnce(10);
  }
  if (sim.output().counters.accepted == 0) state.SkipWithError("no command was accepted");
  state.counters["rtf"] = benchmark::Counter(static_cast<double>(sim.utime() - t0) * 1e-6,
                                             benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimNodeLockstepWithController)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
