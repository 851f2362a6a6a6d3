// Teaching in gravity compensation through the whole driver path, in lockstep on one thread: the
// real ControllerNode (joint_impedance on) publishes LWR_COMMAND and LWR_IMPEDANCE_COMMAND on
// memq, kitt-fri's FriNode in KRL strategy 30 answers the KRC emulator over 127.0.0.1, whose
// plant is the simulated arm in torque mode (FriPlant). A hand on the flange (a SIM push) moves
// the arm at zero stiffness, the recording is the demonstration, STOP holds the arm at the
// execute stiffness. The same push under the position-mode admittance (strategy 10, the
// fallback) is the comparison: it moves the flange by what the admittance law allows.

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
#include "kitt/sim/simulator.hpp"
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
