// Teaching in gravity compensation through the whole driver path, in lockstep on one thread: the
// real ControllerNode (joint_impedance on) publishes LWR_COMMAND and LWR_IMPEDANCE_COMMAND on
// memq, kitt-fri's FriNode in KRL strategy 30 answers the KRC emulator over 127.0.0.1, whose
// plant is the simulated arm in torque mode (FriPlant). A hand on the flange (a SIM push) moves
// the arm at zero stiffness, the recording is the demonstration, STOP holds the arm at the
// execute stiffness. The same push under the position-mode admittance (strategy 10, the
// fallback) is the comparison: it moves the flange by what the admittance law allows.
// Fig. 6 on the driver path: the IMPEDANCE execution (Cartesian impedance at the flange, kitt's
// own law) runs through joint impedance at zero stiffness with its torques as kitt-fri's added
// torque, and tracks like the same execution on kitt-sim's torque mode directly.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>

#include "fault_support.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_node.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/channels.hpp"
#include "kitt/demonstration_t.hpp"
#include "kitt/fri/emulator.hpp"
#include "kitt/fri/fri_node.hpp"
#include "kitt/harness/fri_lockstep.hpp"
#include "kitt/sim/fri_plant.hpp"
#include "kitt/sim/sim_node.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/fake_plant.hpp"
#include "kitt/test/paths.hpp"
#include "kitt/ttc_status_t.hpp"

namespace kitt::fri {
namespace {

// scenarios/robot_task.yaml: the flange at the grasp position, pointing down.
constexpr std::array<double, 7> kTaskHome = {0.4531, 1.0969, -0.0444, -1.6874,
                                             0.1124, 0.3598, 0.3276};

struct Watch {
  kitt::ttc_status_t ttc;
  int64_t ttc_count = 0;
  kitt::demonstration_t demo;
  int demos = 0;
  void onTtc(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    if (ttc.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0) ++ttc_count;
  }
  void onDemo(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    if (demo.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) >= 0) ++demos;
  }
};

struct Taught {
  double moved = 0.0;        ///< m, flange displacement over the push
  double demo_span = 0.0;    ///< m, last - first recorded flange position
  double demo_vs_arm = 0.0;  ///< m, |demo's last point - the flange when the recording stopped|
  double after_stop = 0.0;   ///< m, flange motion in the 0.5 s after STOP settled
  double min_stiffness = 0.0;  ///< Nm/rad, smallest the KRC applied in command mode
};

class GravityTeach : public ::testing::Test {
 protected:
  GravityTeach()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")) {}

  // Teach with a 3 N push on the flange along +y for 0.4 s, recorded.
  Taught teach(bool gravity_compensation) {
    core::JointVector q0(7);
    for (int j = 0; j < 7; ++j) q0(j) = kTaskHome[static_cast<size_t>(j)];
    sim::SimParams sp;
    sp.mode = gravity_compensation ? sim::ControlMode::kTorque : sim::ControlMode::kPosition;
    // Joint friction of the gravity-compensated arm (the model has none, and its wrist links
    // are light): 2 Nm s/rad per joint, our choice.
    sp.torque_mode_damping = 2.0;
    sim_ = std::make_unique<sim::Simulator>(model_, q0, sp);
    plant_ = std::make_unique<sim::FriPlant>(*sim_);
    DriverParams params = DriverParams::fromModel(model_);
    params.start_guard = 0.3;
    params.strategy = gravity_compensation ? kKrlStrategyJointImpedance : kKrlStrategyPosition;
    fri_ = std::make_unique<harness::FriLockstep>(
        lcm_, *plant_, harness::FriLockstepConfig{.params = params, .simulated_clock = true});
    controller::ControllerParams cp =
        controller::loadParams(test::sourcePath("scenarios/controller_task.yaml"), 7);
    cp.joint_impedance = gravity_compensation;
    controller_ = std::make_unique<controller::Controller>(model_, cp);
    controller_node_ = std::make_unique<controller::ControllerNode>(lcm_, *controller_);
    lcm_.subscribe(channels::kTtcStatus, &Watch::onTtc, &watch_);
    lcm_.subscribe(channels::kDemonstration, &Watch::onDemo, &watch_);
    KrcEmulator& krc = fri_->krc();
    const int32_t strategy = params.strategy;
    EXPECT_TRUE(fri_->runUntil([&] {
      return krc.state() == State::kCmd && krc.drivesOn() && krc.strategy() == strategy &&
             fri_->node().state().hold_reason == HoldReason::kNone;
    }, 4000)) << "not following; hold reason " << toString(fri_->node().state().hold_reason);
    faults::sendCommand(lcm_, 1, kitt::teach_command_t::TEACH, "ee");
    // TEACH tares first (tare_time at rest); then the hand guiding starts.
    EXPECT_TRUE(fri_->runUntil([&] {
      return watch_.ttc.mode == kitt::ttc_status_t::MODE_TEACH && !watch_.ttc.taring;
    }, 4000));
    fri_->runUntil([] { return false; }, 200);
    faults::sendCommand(lcm_, 2, kitt::teach_command_t::RECORD_START, "ee");
    fri_->runUntil([] { return false; }, 100);
    const core::Vector3 before = sim_->output().X_WT.translation();
    sim::Push push;
    push.body = 7;
    push.f_W = core::Vector3(0.0, 3.0, 0.0);
    push.duration = 0.4;
    EXPECT_TRUE(plant_->addPush(push));
    fri_->runUntil([] { return false; }, 700);  // the push and 0.3 s after it
    EXPECT_EQ(watch_.ttc.mode, kitt::ttc_status_t::MODE_TEACH) << "the hand guiding went on";
    Taught r;
    const core::Vector3 after = sim_->output().X_WT.translation();
    r.moved = (after - before).norm();
    faults::sendCommand(lcm_, 3, kitt::teach_command_t::RECORD_STOP, "ee");
    EXPECT_TRUE(fri_->runUntil([&] { return watch_.demos > 0; }, 500)) << "no demonstration";
    const core::Vector3 at_stop = sim_->output().X_WT.translation();
    if (watch_.demos > 0) {
      const kitt::demonstration_t& d = watch_.demo;
      const auto last = static_cast<size_t>(d.num_samples - 1);
      core::Vector3 first_p(d.position[0][0], d.position[0][1], d.position[0][2]);
      core::Vector3 last_p(d.position[last][0], d.position[last][1], d.position[last][2]);
      r.demo_span = (last_p - first_p).norm();
      r.demo_vs_arm = (last_p - at_stop).norm();
    }
    faults::sendCommand(lcm_, 4, kitt::teach_command_t::STOP, "");
    fri_->runUntil([] { return false; }, 300);
    const core::Vector3 settled = sim_->output().X_WT.translation();
    fri_->runUntil([] { return false; }, 500);
    r.after_stop = (sim_->output().X_WT.translation() - settled).norm();
    r.min_stiffness = krc.stats().min_stiffness;
    EXPECT_EQ(krc.stats().command_errors, 0);
    EXPECT_EQ(krc.stats().interpolation_errors, 0);
    EXPECT_EQ(fri_->node().state().hold_reason, HoldReason::kNone);
    return r;
  }

  core::KinematicModel model_;
  lcm::LCM lcm_{"memq://"};
  std::unique_ptr<sim::Simulator> sim_;
  std::unique_ptr<sim::FriPlant> plant_;
  std::unique_ptr<harness::FriLockstep> fri_;
  std::unique_ptr<controller::Controller> controller_;
  std::unique_ptr<controller::ControllerNode> controller_node_;
  Watch watch_;
};

// The tracking of an IMPEDANCE execution of a 2 s line (0.1 m along y) on the arm in torque mode
// (0.3 Nm s/rad joint damping, as scenarios/impedance.yaml): largest and final |x_d - x|.
struct Tracking {
  double max_error = 0.0;
  double final_error = 0.0;
  int64_t steps = 0;
};

class ImpedancePath : public GravityTeach {
 protected:
  static sim::SimParams torqueSim() {
    sim::SimParams sp;
    sp.mode = sim::ControlMode::kTorque;
    sp.torque_mode_damping = 0.3;
    return sp;
  }
  core::JointVector taskHome() const {
    core::JointVector q0(7);
    for (int j = 0; j < 7; ++j) q0(j) = kTaskHome[static_cast<size_t>(j)];
    return q0;
  }
  // Publishes the line from the flange and EXECUTE impedance 1; steps with @p cycle until the
  // execution ends, recording the error.
  template <typename Cycle>
  Tracking execute(const Cycle& cycle) {
    for (int i = 0; i < 600; ++i) cycle();  // past the guards
    const core::Vector3 a = sim_->output().X_WT.translation();
    const kitt::primitive_t line =
        controller::testing::linePrimitive(a, a + core::Vector3(0.0, 0.1, 0.0), 2.0);
    lcm_.publish(channels::kPrimitive, &line);
    faults::sendCommand(lcm_, 11, kitt::teach_command_t::EXECUTE, "ee", {{"impedance", 1.0}});
    Tracking t;
    bool started = false;
    for (int i = 0; i < 6000; ++i) {
      cycle();
      const bool running = watch_.ttc.mode == kitt::ttc_status_t::MODE_IMPEDANCE;
      if (running) {
        started = true;
        t.max_error = std::max(t.max_error, watch_.ttc.ee_position_error);
        t.final_error = watch_.ttc.ee_position_error;
        ++t.steps;
      } else if (started) {
        break;
      }
    }
    return t;
  }
};

TEST_F(ImpedancePath, Fig6ImpedanceThroughJointImpedanceTracksLikeTheSimulatorsTorqueMode) {
  // Directly: kitt-sim's node in lockstep, torque mode, the controller's torque commands.
  Tracking direct;
  {
    lcm::LCM bus("memq://");
    sim::Simulator sim(model_, taskHome(), torqueSim());
    sim::SimNodeConfig nc;
    nc.lockstep = true;
    nc.lockstep_timeout = 1.0;
    nc.log_rejections = false;
    sim::SimNode sim_node(bus, sim, nc);
    controller::Controller controller(
        model_, controller::loadParams(test::sourcePath("scenarios/controller_task.yaml"), 7));
    controller::ControllerNode node(bus, controller);
    Watch w;
    bus.subscribe(channels::kTtcStatus, &Watch::onTtc, &w);
    for (int i = 0; i < 600; ++i) sim_node.spinOnce(50);
    const core::Vector3 a = sim.output().X_WT.translation();
    const kitt::primitive_t line =
        controller::testing::linePrimitive(a, a + core::Vector3(0.0, 0.1, 0.0), 2.0);
    bus.publish(channels::kPrimitive, &line);
    faults::sendCommand(bus, 11, kitt::teach_command_t::EXECUTE, "ee", {{"impedance", 1.0}});
    bool started = false;
    for (int i = 0; i < 6000; ++i) {
      sim_node.spinOnce(50);
      if (w.ttc.mode == kitt::ttc_status_t::MODE_IMPEDANCE) {
        started = true;
        direct.max_error = std::max(direct.max_error, w.ttc.ee_position_error);
        direct.final_error = w.ttc.ee_position_error;
        ++direct.steps;
      } else if (started) {
        break;
      }
    }
  }
  // Through kitt-fri in strategy 30 and the KRC emulator (joint_impedance on).
  sim_ = std::make_unique<sim::Simulator>(model_, taskHome(), torqueSim());
  plant_ = std::make_unique<sim::FriPlant>(*sim_);
  DriverParams params = DriverParams::fromModel(model_);
  params.start_guard = 0.3;
  params.strategy = kKrlStrategyJointImpedance;
  fri_ = std::make_unique<harness::FriLockstep>(
      lcm_, *plant_, harness::FriLockstepConfig{.params = params, .simulated_clock = true});
  controller::ControllerParams cp =
      controller::loadParams(test::sourcePath("scenarios/controller_task.yaml"), 7);
  cp.joint_impedance = true;
  controller_ = std::make_unique<controller::Controller>(model_, cp);
  controller_node_ = std::make_unique<controller::ControllerNode>(lcm_, *controller_);
  lcm_.subscribe(channels::kTtcStatus, &Watch::onTtc, &watch_);
  KrcEmulator& krc = fri_->krc();
  ASSERT_TRUE(fri_->runUntil([&] {
    return krc.state() == State::kCmd && krc.drivesOn() &&
           krc.strategy() == kKrlStrategyJointImpedance;
  }, 4000));
  double stiffness_during = 0.0;
  double torque_during = 0.0;
  int impedance_cycles = 0;
  const Tracking fri = execute([&] {
    fri_->cycle();
    if (watch_.ttc.mode != kitt::ttc_status_t::MODE_IMPEDANCE) return;
    // From the execute stiffness down to 0 at kitt-fri's rate limit: 50 ms.
    if (++impedance_cycles <= 50) return;
    for (size_t j = 0; j < 7; ++j) {
      stiffness_during = std::max(stiffness_during, krc.impedance().stiffness[j]);
      torque_during = std::max(torque_during, std::fabs(krc.impedance().torque[j]));
    }
  });
  std::printf("Fig. 6 impedance, 0.1 m in 2 s: directly max %.2f mm final %.2f mm (%lld steps); "
              "through kitt-fri max %.2f mm final %.2f mm (%lld steps); KRC |torque| max %.2f Nm, "
              "clamped %lld, rate limited %lld\n",
              direct.max_error * 1e3, direct.final_error * 1e3,
              static_cast<long long>(direct.steps), fri.max_error * 1e3, fri.final_error * 1e3,
              static_cast<long long>(fri.steps), torque_during,
              static_cast<long long>(fri_->node().state().counters.impedance_clamped),
              static_cast<long long>(fri_->node().state().counters.impedance_rate_limited));
  ASSERT_GT(direct.steps, 1900);
  ASSERT_GT(fri.steps, 1900);
  // Measured: 5.48 mm directly, 5.43 mm through kitt-fri; 0.50 Nm of added torque at most.
  EXPECT_EQ(stiffness_during, 0.0) << "zero stiffness after the 50 ms ramp";
  EXPECT_GT(torque_during, 0.25) << "the law's torques reached the KRC";
  EXPECT_NEAR(fri.max_error, direct.max_error, 0.1 * direct.max_error);
  EXPECT_NEAR(fri.final_error, direct.final_error, 0.1 * direct.final_error);
  EXPECT_EQ(krc.stats().command_errors, 0);
}

TEST_F(GravityTeach, TheArmMovesFreelyUnderTheHandAndTheMotionIsTheDemonstration) {
  const Taught r = teach(true);
  std::printf("gravity compensation: 3 N for 0.4 s moved the flange %.1f mm; demonstration "
              "span %.1f mm, its end %.2f mm from the flange; %.3f mm after STOP; KRC min "
              "stiffness %.0f Nm/rad\n",
              r.moved * 1e3, r.demo_span * 1e3, r.demo_vs_arm * 1e3, r.after_stop * 1e3,
              r.min_stiffness);
  EXPECT_EQ(r.min_stiffness, 0.0) << "the KRC ran zero stiffness";
  // Measured: 135.1 mm moved, the demonstration spans 133.7 mm and ends 1.6 mm from the flange
  // (a 10 ms recording period on an arm still coasting), 0.000 mm after STOP (the servo).
  EXPECT_GT(r.moved, 0.068);
  EXPECT_NEAR(r.demo_span, r.moved, 0.05 * r.moved) << "the recording is the hand's motion";
  EXPECT_LT(r.demo_vs_arm, 3.2e-3);
  EXPECT_LT(r.after_stop, 1e-3) << "STOP holds at the execute stiffness";
}

TEST_F(GravityTeach, TheSamePushMovesTwoMillimetresUnderThePositionModeAdmittance) {
  const Taught r = teach(false);
  std::printf("position-mode admittance: 3 N for 0.4 s moved the flange %.2f mm\n", r.moved * 1e3);
  // The admittance moves by c (|f| - dead band) t = 0.005 m/(N s) x (3 - 2) N x 0.4 s = 2 mm
  // (measured 1.91 mm): a heavy arm, against 135 mm in gravity compensation.
  EXPECT_NEAR(r.moved, 2e-3, 0.5e-3);
}

}  // namespace
}  // namespace kitt::fri
