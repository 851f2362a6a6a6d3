#include "recorded_session.hpp"

#include <lcm/lcm-cpp.hpp>

#include "kitt/test/fake_plant.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/core/check.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/sim_push_t.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller::replay {

namespace {

// Copies the controller's inputs and its commands into a log file.
struct Recorder {
  explicit Recorder(const std::string& path) : log(path, "w") {}
  void onAny(const lcm::ReceiveBuffer* rbuf, const std::string& channel) {
    if (channel != channels::kLwrStatus && channel != channels::kLwrCommand &&
        channel != channels::kTeachCommand && channel != channels::kPrimitive) {
      return;
    }
    lcm::LogEvent e{};
    e.eventnum = n++;
    e.timestamp = n;
    e.channel = channel;
    e.datalen = static_cast<int32_t>(rbuf->data_size);
    e.data = rbuf->data;
    if (log.writeEvent(&e) != 0) ++write_errors;
  }
  lcm::LogFile log;
  int64_t n = 0;
  int64_t write_errors = 0;
};

kitt::sim_push_t push(const char* link, double fx, double fy, double fz, double duration) {
  kitt::sim_push_t p{};
  p.link = link;
  p.force[0] = fx;
  p.force[1] = fy;
  p.force[2] = fz;
  p.duration = duration;
  return p;
}

}  // namespace

void recordSession(const std::string& path) {
  const core::KinematicModel model =
      core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7");
  const ControllerParams params = loadParams(test::sourcePath("robots/controller.yaml"), 7);
  core::JointVector home(7);
  home << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  lcm::LCM lcm("memq://");
  sim::Simulator sim(model, home);
  sim::SimNodeConfig cfg;
  cfg.lockstep = true;
  cfg.log_rejections = false;
  sim::SimNode sim_node(lcm, sim, cfg);
  Controller controller(model, params);
  ControllerNode node(lcm, controller);
  Recorder recorder(path);
  if (!recorder.log.good()) throw core::ConfigError(path + ": cannot write the LCM log");
  lcm.subscribe(".*", &Recorder::onAny, &recorder);
  const auto runUntil = [&](int64_t t_us) {
    for (int i = 0; i < 100000 && sim.utime() < t_us; ++i) sim_node.spinOnce(50);
  };
  int32_t sequence = 0;
  const auto send = [&](const kitt::teach_command_t& c) {
    lcm.publish(channels::kTeachCommand, &c);
  };
  runUntil(100000);
  // Teach mode: the tare holds the arm for tare_time (robots/controller.yaml), then the
  // admittance follows a 20 N push on the flange for 0.3 s.
  send(testing::command(kitt::teach_command_t::TEACH, ++sequence));
  runUntil(350000);
  const kitt::sim_push_t teach_push = push("link_7", 0.0, 20.0, 0.0, 0.3);
  lcm.publish(channels::kSimPush, &teach_push);
  runUntil(800000);
  send(testing::command(kitt::teach_command_t::STOP, ++sequence));
  runUntil(900000);
  // An execution after its tare: a 1.5 s line; a 25 N push on the flange from 0.5 s on for
  // 0.5 s.
  const core::Vector3 a = sim.output().X_WT.translation();
  const kitt::primitive_t p =
      testing::linePrimitive(a, a + core::Vector3(0.0, 0.08, -0.04), 1.5);
  lcm.publish(channels::kPrimitive, &p);
  send(testing::setParams(++sequence, {{"fi", 5.0}, {"fs", 15.0}}));
  send(testing::command(kitt::teach_command_t::EXECUTE, ++sequence, "ee"));
  runUntil(1600000);
  const kitt::sim_push_t exec_push = push("link_7", 0.0, -25.0, 0.0, 0.5);
  lcm.publish(channels::kSimPush, &exec_push);
  runUntil(2900000);
  send(testing::command(kitt::teach_command_t::STOP, ++sequence));
  runUntil(3000000);
  if (recorder.write_errors > 0) throw core::ConfigError(path + ": write errors");
}

}  // namespace kitt::controller::replay
