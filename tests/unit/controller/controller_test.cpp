// The controller step on a fake kinematic plant: tracking, interaction by Table I, recording and
// demonstrations, teach mode, grasp and release by touch and the gripper, limits, bad input,
// parameters, no allocation, and the measured comparison of TTC against a hard switch of stacks.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "kitt/test/fake_plant.hpp"
#include "kitt/controller/controller.hpp"
#include "kitt/controller/controller_codec.hpp"
#include "kitt/controller/params_file.hpp"
#include "kitt/core/check.hpp"
#include "kitt/test/allocation_counter.hpp"
#include "kitt/test/paths.hpp"

namespace kitt::controller {
namespace {

using testing::FakePlant;
using testing::linePrimitive;
using T = kitt::teach_command_t;

Eigen::VectorXd homeQ() {
  Eigen::VectorXd q(7);
  q << 0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0;
  return q;
}

// A non-planar start near home, so that pushes load many joints.
Eigen::VectorXd startQ() {
  Eigen::VectorXd q(7);
  q << 0.2, 0.8, 0.15, -1.5, 0.1, 0.75, 0.05;
  return q;
}

class ControllerTest : public ::testing::Test {
 protected:
  ControllerTest()
      : model_(core::KinematicModel::fromUrdfFile(test::lwrUrdfPath(), "link_0", "link_7")) {}

  void make(const ControllerParams& params, const Eigen::VectorXd& q0 = startQ()) {
    controller_ = std::make_unique<Controller>(model_, params);
    plant_ = std::make_unique<FakePlant>(model_, q0);
    stepOnce();
  }
  void make() { make(defaultParams(7)); }

  void stepOnce() {
    const StepStatus s = controller_->step(plant_->status(), out_);
    ASSERT_NE(s, StepStatus::kUninitialized);
    plant_->apply(out_.command);
  }
  void run(double seconds) {
    const int steps = static_cast<int>(std::lround(seconds * 1000));
    for (int k = 0; k < steps; ++k) stepOnce();
  }
  // Step while the tare that TEACH and EXECUTE begin runs (the arm is held still meanwhile).
  void settleTare() {
    int steps = 0;
    while (controller_->state().tasks.tare.active && steps++ < 10000) stepOnce();
    ASSERT_FALSE(controller_->state().tasks.tare.active);
  }

  // An "ee" primitive from the current flange position by @p delta over @p duration.
  void executeLine(const core::Vector3& delta, double duration, int sequence = 1) {
    const core::Vector3 a = plant_->flange();
    ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + delta, duration)));
    ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, sequence)), CommandResult::kOk);
    settleTare();
  }

  core::KinematicModel model_;
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<FakePlant> plant_;
  ControllerOutput out_;
};

TEST_F(ControllerTest, TracksAPrimitiveWithoutPush) {
  make();
  executeLine(core::Vector3(0.05, 0.12, -0.08), 3.0);
  EXPECT_EQ(controller_->mode(), Mode::kExecute);
  double worst = 0.0;
  double worst_ori = 0.0;
  while (controller_->mode() == Mode::kExecute) {
    stepOnce();
    worst = std::max(worst, out_.ee_error);
    worst_ori = std::max(worst_ori, out_.ori_error.norm());
  }
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(worst_ori, 1e-4);
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_EQ(controller_->lastCommandSequence(), 1);
  EXPECT_FALSE(out_.demonstrations_ready);  // no interaction, nothing to refine
}

// A driver that holds (its set-point stays while the command moves on): after setpoint_hold_time
// with the set-point beyond setpoint_tolerance, the execution stops (HELD, counted), the command
// restarts from the measured position (no jump), and once the driver follows again the next
// EXECUTE runs to its end, without a restart of anything.
TEST_F(ControllerTest, ADriverHoldStopsTheExecutionAndCommandsGoOnAfterIt) {
  make();
  const ControllerParams& p = controller_->params();
  executeLine(core::Vector3(0.05, 0.12, 0.0), 3.0);
  run(0.5);
  ASSERT_EQ(controller_->mode(), Mode::kExecute);
  plant_->hold(true);
  const core::JointVector held = plant_->status().q;
  int steps = 0;
  double away_at_detection = 0.0;
  while (controller_->mode() == Mode::kExecute && steps < 3000) {
    away_at_detection = (out_.command.q - held).cwiseAbs().maxCoeff();
    stepOnce();
    ++steps;
  }
  ASSERT_EQ(controller_->mode(), Mode::kHeld) << steps << " steps";
  EXPECT_EQ(controller_->counters().driver_holds, 1);
  // Detected once the command was setpoint_tolerance away, setpoint_hold_time later (1 ms steps).
  EXPECT_GT(away_at_detection, p.setpoint_tolerance);
  EXPECT_LT(away_at_detection, p.setpoint_tolerance + 0.01);
  // The command restarted from the measured (held) arm: no jump when the driver takes it.
  EXPECT_EQ(out_.command.q, held);
  run(0.2);
  EXPECT_EQ(controller_->mode(), Mode::kHeld);  // says so until the next command
  EXPECT_EQ(out_.command.q, held);
  EXPECT_EQ(controller_->counters().driver_holds, 1);
  plant_->hold(false);
  run(0.1);
  EXPECT_EQ(controller_->mode(), Mode::kHeld);
  // Commands are taken again: the primitive from where the arm is, to its end.
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 2)), CommandResult::kOk);
  int executing = 0;
  while (controller_->mode() != Mode::kIdle && executing < 10000) {
    stepOnce();
    ++executing;
  }
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_LT(out_.ee_error, 1e-4);
  EXPECT_EQ(controller_->counters().driver_holds, 1);
}

// Off with setpoint_tolerance = 0: the execution runs on (the pre-issue-16 behaviour).
TEST_F(ControllerTest, WithoutTheSetpointCheckADriverHoldIsNotSeen) {
  ControllerParams p = defaultParams(7);
  p.setpoint_tolerance = 0.0;
  make(p);
  executeLine(core::Vector3(0.05, 0.12, 0.0), 3.0);
  run(0.5);
  plant_->hold(true);
  run(1.0);
  EXPECT_EQ(controller_->mode(), Mode::kExecute);
  EXPECT_EQ(controller_->counters().driver_holds, 0);
}

TEST_F(ControllerTest, ApproachesTheStartFirst) {
  make();
  const core::Vector3 a = plant_->flange() + core::Vector3(0.0, 0.05, 0.0);
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + core::Vector3(0.05, 0, 0), 2.0)));
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 3)), CommandResult::kOk);
  stepOnce();
  EXPECT_EQ(out_.execution_time, 0.0);  // approaching
  run(2.2);                             // 1.875 * 0.05 / 0.05 = 1.9 s approach
  EXPECT_GT(out_.execution_time, 0.0);
  EXPECT_LT((plant_->flange() - a).norm(), 0.01);
}

TEST_F(ControllerTest, ElbowPushBelowFsMovesTheElbowNotTheEndEffector) {
  make();
  executeLine(core::Vector3(0.03, 0.05, 0.0), 4.0);
  run(0.5);
  const core::Vector3 elbow_before = plant_->point(4);
  plant_->push(4, core::Vector3(0.0, 10.0, 0.0));  // 10 N: fi <= f < fs
  double worst = 0.0;
  int in_null_space = 0;
  for (int k = 0; k < 1500; ++k) {
    stepOnce();
    worst = std::max(worst, out_.ee_error);
    if (out_.desired_stack == kStackEeIc) ++in_null_space;
  }
  EXPECT_GT(in_null_space, 1400);
  EXPECT_EQ(out_.contact.body, 4);
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT((plant_->point(4) - elbow_before).norm(), 0.02);
}

TEST_F(ControllerTest, EndEffectorPushAboveFsMakesTheEndEffectorFollow) {
  make();
  executeLine(core::Vector3(0.0, 0.0, 0.0), 4.0);
  run(0.5);
  const core::Vector3 before = plant_->flange();
  const core::Vector3 f(0.0, -20.0, 0.0);
  plant_->push(7, f);
  run(1.5);
  EXPECT_EQ(out_.desired_stack, kStackIcEe);
  EXPECT_GT(out_.weights(kStackIcEe), 0.99);
  const core::Vector3 moved = plant_->flange() - before;
  // Follows the push: c |f| = 0.1 m/s for most of 1.5 s (the transition takes ~0.4 s).
  EXPECT_GT(moved.dot(f.normalized()), 0.08);
  EXPECT_LT(out_.ori_error.norm(), 1e-3);  // orientation still held by T_ee
}

// Above fs on the elbow, [T_ic, T_ee] leads: the elbow follows the hand and the flange leaves the
// primitive where T_ic's null space cannot hold it, but the end-effector reference stays the
// primitive's (only a hand on the end effector moves it), so the flange is back on the
// primitive when the push ends. A push on the flange moves the reference (the correction).
TEST_F(ControllerTest, ElbowPushAboveFsLeavesTheEndEffectorReferenceOnThePrimitive) {
  make();
  executeLine(core::Vector3(0.03, 0.05, 0.0), 5.0);
  run(0.5);
  plant_->push(4, core::Vector3(0.0, 25.0, 10.0));  // above fs
  double shift = 0.0;       // |reference - primitive| during the push
  double off_path = 0.0;    // |flange - primitive| during the push
  int interaction_first = 0;
  for (int k = 0; k < 1500; ++k) {
    stepOnce();
    shift = std::max(shift, (out_.ee_desired - out_.ee_primitive).norm());
    off_path = std::max(off_path, out_.ee_primitive_error);
    if (out_.desired_stack == kStackIcEe) ++interaction_first;
  }
  EXPECT_GT(interaction_first, 1400);
  EXPECT_EQ(out_.contact.body, 4);
  EXPECT_EQ(shift, 0.0);
  EXPECT_GT(off_path, 0.065);  // measured 130 mm: the push moved the flange
  plant_->push(0, core::Vector3::Zero());
  run(1.5);
  // Measured 2e-7 m, the free-motion tracking error of the fake plant.
  EXPECT_LT(out_.ee_primitive_error, 5e-7);
  std::printf("elbow push above fs: flange up to %.2f mm off the primitive, %.2e m after\n",
              1e3 * off_path, out_.ee_primitive_error);

  // The same push on the flange: the reference follows it.
  make();
  executeLine(core::Vector3(0.03, 0.05, 0.0), 5.0);
  run(0.5);
  plant_->push(7, core::Vector3(0.0, 25.0, 10.0));
  run(1.5);
  const double flange_shift = (out_.ee_desired - out_.ee_primitive).norm();
  std::printf("flange push above fs: reference %.2f mm off the primitive, EE error %.3f mm\n",
              1e3 * flange_shift, 1e3 * out_.ee_error);
  EXPECT_GT(flange_shift, 0.061);  // measured 122.5 mm
  EXPECT_LT(out_.ee_error, 0.011);  // measured 5.5 mm
}

// The correction shift of one execution does not leak into the next one's approach (seen in the
// ee-refine session: the second execution's reference started 18 cm off).
TEST_F(ControllerTest, NextExecutionStartsWithoutThePreviousCorrectionShift) {
  make();
  executeLine(core::Vector3(0.0, 0.0, 0.0), 3.0);
  run(0.5);
  plant_->push(7, core::Vector3(0.0, -20.0, 0.0));  // above fs: the arm follows the human
  run(1.5);
  plant_->push(0, core::Vector3::Zero());
  while (controller_->mode() == Mode::kExecute) stepOnce();
  const core::Vector3 a = plant_->flange() + core::Vector3(0.0, 0.05, 0.0);
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + core::Vector3(0.05, 0, 0), 2.0, "ee", 2)));
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 2)), CommandResult::kOk);
  stepOnce();
  EXPECT_EQ(out_.execution_time, 0.0);  // approaching from where the arm is
  EXPECT_LT(out_.ee_error, 1e-3);
  run(2.2);
  EXPECT_LT((plant_->flange() - a).norm(), 0.01);
}

TEST_F(ControllerTest, PushAtTheEndEffectorBetweenFiAndFsDoesNotMoveIt) {
  make();
  executeLine(core::Vector3(0.0, 0.0, 0.0), 3.0);
  run(0.3);
  plant_->push(7, core::Vector3(8.0, 0.0, 0.0));
  run(1.0);
  EXPECT_EQ(out_.desired_stack, kStackEeIc);
  EXPECT_LT(out_.ee_error, 1e-3);  // [T_ee, T_ic] conflict: T_ee wins
}

TEST_F(ControllerTest, HysteresisKeepsTheStackNearAThreshold) {
  ControllerParams p = defaultParams(7);
  make(p);
  executeLine(core::Vector3(0.0, 0.0, 0.0), 3.0);
  run(0.2);
  plant_->push(4, core::Vector3(0.0, 5.5, 0.0));
  run(0.05);
  EXPECT_EQ(out_.desired_stack, kStackEeIc);
  plant_->push(4, core::Vector3(0.0, 4.5, 0.0));  // below fi, within the band
  run(0.05);
  EXPECT_EQ(out_.desired_stack, kStackEeIc);
  plant_->push(4, core::Vector3(0.0, 3.5, 0.0));  // below fi - h
  run(0.05);
  EXPECT_EQ(out_.desired_stack, kStackEe);
}

TEST_F(ControllerTest, RefinementDemonstrationsAfterAnExecutionWithInteraction) {
  make();
  executeLine(core::Vector3(0.04, 0.04, 0.0), 3.0);
  run(1.0);
  plant_->push(7, core::Vector3(0.0, 0.0, -20.0));
  run(0.5);
  plant_->push(4, core::Vector3(0.0, 10.0, 0.0));
  run(0.5);
  plant_->push(0, core::Vector3::Zero());
  while (controller_->mode() == Mode::kExecute) stepOnce();
  EXPECT_TRUE(out_.demonstrations_ready);
  std::vector<kitt::demonstration_t> demos;
  takeDemonstrations(*controller_, demos);
  ASSERT_EQ(demos.size(), 2u);
  const auto& ee = demos[0];
  EXPECT_EQ(ee.primitive, "ee");
  EXPECT_EQ(ee.kind, kitt::demonstration_t::KIND_REFINEMENT);
  EXPECT_EQ(ee.base_version, 1);
  EXPECT_NEAR(ee.correction_start, 1.0, 0.011);
  EXPECT_EQ(ee.num_samples, 301);
  EXPECT_EQ(ee.t.front(), 0.0);
  EXPECT_NEAR(ee.t.back(), 3.0, 1e-9);
  EXPECT_EQ(ee.sample_period, 0.01);
  ASSERT_EQ(ee.dim_names.size(), 3u);
  EXPECT_EQ(ee.dim_names[2], "z");
  EXPECT_EQ(ee.id, "ee-" + std::to_string(ee.utime));
  // The flange moved down with the push: the recording shows it.
  double lowest = 1e9;
  for (const auto& x : ee.position) lowest = std::min(lowest, x[2]);
  EXPECT_LT(lowest, ee.position.front()[2] - 0.01);
  const auto& elbow = demos[1];
  EXPECT_EQ(elbow.primitive, "link_4");
  EXPECT_EQ(elbow.base_version, 0);  // no null-space primitive yet: teaches one
  EXPECT_NEAR(elbow.correction_start, 1.5, 0.011);
  EXPECT_NEAR(elbow.point_in_link[2], model_.bodyEndPoint(4).z(), 1e-12);
  demos.clear();
  takeDemonstrations(*controller_, demos);
  EXPECT_TRUE(demos.empty());
}

TEST_F(ControllerTest, ABriefContactOnAnotherLinkTeachesNothing) {
  // A push along the tool axis is momentarily attributed to link_4 (no wrist joint loaded):
  // shorter than min_correction_time, such a blip must not teach a null-space primitive.
  make();
  executeLine(core::Vector3(0.04, 0.04, 0.0), 3.0);
  run(1.0);
  plant_->push(7, core::Vector3(0.0, 0.0, -20.0));
  run(0.8);
  plant_->push(4, core::Vector3(0.0, 20.0, 0.0));
  run(0.1);
  plant_->push(0, core::Vector3::Zero());
  while (controller_->mode() == Mode::kExecute) stepOnce();
  std::vector<kitt::demonstration_t> demos;
  takeDemonstrations(*controller_, demos);
  ASSERT_EQ(demos.size(), 1u);
  EXPECT_EQ(demos[0].primitive, "ee");
}

TEST_F(ControllerTest, NullSpacePrimitiveRunsInTheNullSpaceOfTheEndEffectorTask) {
  make();
  const core::Vector3 a = plant_->flange();
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a, 3.0)));
  // The elbow point (end of link_4) is asked to move 4 cm sideways.
  const core::Vector3 e = plant_->point(4);
  kitt::primitive_t ns = linePrimitive(e, e + core::Vector3(0.0, 0.04, 0.0), 3.0, "link_4", 2);
  const core::Vector3 end = model_.bodyEndPoint(4);
  for (int i = 0; i < 3; ++i) ns.point_in_link[i] = end(i);
  ASSERT_TRUE(setPrimitive(*controller_, ns));
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 1)), CommandResult::kOk);
  double worst_ee = 0.0;
  while (controller_->mode() == Mode::kExecute) {
    stepOnce();
    worst_ee = std::max(worst_ee, out_.ee_error);
  }
  EXPECT_LT(worst_ee, 1e-4);
  EXPECT_GT((plant_->point(4) - e).y(), 0.02);
}

TEST_F(ControllerTest, TeachModeRecordsABatchDemonstration) {
  make();
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::TEACH, 5)), CommandResult::kOk);
  settleTare();
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::RECORD_START, 6, "ee")), CommandResult::kOk);
  const core::Vector3 before = plant_->flange();
  run(0.2);
  EXPECT_LT((plant_->flange() - before).norm(), 1e-9);  // nobody touches: the arm stays
  plant_->push(7, core::Vector3(10.0, 0.0, 0.0));
  run(1.0);
  plant_->push(0, core::Vector3::Zero());
  run(0.2);
  EXPECT_GT(plant_->flange().x() - before.x(), 0.03);  // dragged by the human
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::RECORD_STOP, 7)), CommandResult::kOk);
  std::vector<kitt::demonstration_t> demos;
  takeDemonstrations(*controller_, demos);
  ASSERT_EQ(demos.size(), 1u);
  EXPECT_EQ(demos[0].kind, kitt::demonstration_t::KIND_BATCH);
  EXPECT_EQ(demos[0].primitive, "ee");
  EXPECT_EQ(demos[0].correction_start, -1.0);
  EXPECT_NEAR(demos[0].num_samples, 140, 1);
  EXPECT_EQ(controller_->lastCommandSequence(), 7);
  // Orientation was held while dragging.
  EXPECT_LT(out_.ori_error.norm(), 1e-3);
}

TEST_F(ControllerTest, GraspPositionTaughtByTouch) {
  make();
  ASSERT_EQ(applyCommand(*controller_, testing::setParams(1, {{"touch_targets", 1}})), CommandResult::kOk);
  executeLine(core::Vector3(0.05, 0.0, 0.0), 2.0, 2);
  EXPECT_EQ(controller_->mode(), Mode::kWaitGrasp);
  run(0.3);
  EXPECT_EQ(controller_->mode(), Mode::kWaitGrasp);
  plant_->push(7, core::Vector3(0.0, 12.0, 0.0));  // the human drags the end effector
  run(0.8);
  plant_->push(0, core::Vector3::Zero());
  run(0.35);
  ASSERT_TRUE(controller_->graspSet());
  EXPECT_GT(controller_->grasp().y() - plant_->flange().y(), -1e-3);
  EXPECT_EQ(controller_->mode(), Mode::kExecute);
  const core::Vector3 grasp = controller_->grasp();
  while (controller_->mode() == Mode::kExecute) stepOnce();
  // The primitive ran from the grasp position; with no release set, it now waits for one.
  EXPECT_EQ(controller_->mode(), Mode::kWaitRelease);
  EXPECT_NEAR((plant_->flange() - grasp).x(), 0.05, 2e-3);
  // The gripper closed at the grasp and holds the part until a release is taught.
  EXPECT_TRUE(out_.gripper_closed);
  EXPECT_EQ(out_.gripper_changes, 1);
  plant_->push(7, core::Vector3(0.0, 0.0, 12.0));  // the human takes it to the release
  run(0.8);
  plant_->push(0, core::Vector3::Zero());
  run(0.35);
  ASSERT_TRUE(controller_->releaseSet());
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_FALSE(out_.gripper_closed);
  EXPECT_EQ(out_.gripper_changes, 2);
  const core::Vector3 release = controller_->release();
  EXPECT_GT(release.z() - grasp.z(), 0.02);
  // The next execution runs from the grasp to the taught release without waiting: the
  // gripper closes at the start and opens at the end, where the release was taught.
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 3)), CommandResult::kOk);
  settleTare();
  bool closed_in_run = false;
  while (controller_->mode() == Mode::kExecute) {
    stepOnce();
    closed_in_run = closed_in_run || out_.gripper_closed;
  }
  EXPECT_TRUE(closed_in_run);
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_FALSE(out_.gripper_closed);
  EXPECT_EQ(out_.gripper_changes, 4);
  EXPECT_LT((plant_->flange() - release).norm(), 2e-3);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::CLEAR_TARGETS, 4)), CommandResult::kOk);
  EXPECT_FALSE(controller_->graspSet());
  EXPECT_FALSE(controller_->releaseSet());
}

// A correction of the end effector held through the end of the run teaches the release where
// the hand lets go, and that release follows the primitive: the learner's refinement of the
// run carries it, so the next execution ends at the primitive's own end (no end offset).
TEST_F(ControllerTest, ACorrectionHeldToTheEndTeachesTheReleaseAndItFollowsThePrimitive) {
  make();
  ASSERT_EQ(applyCommand(*controller_, testing::setParams(1, {{"touch_targets", 1}})), CommandResult::kOk);
  executeLine(core::Vector3(0.05, 0.0, 0.0), 2.0, 2);
  ASSERT_EQ(controller_->mode(), Mode::kWaitGrasp);
  plant_->push(7, core::Vector3(0.0, 12.0, 0.0));
  run(0.5);
  plant_->push(0, core::Vector3::Zero());
  run(0.35);
  ASSERT_EQ(controller_->mode(), Mode::kExecute);
  run(1.0);
  plant_->push(7, core::Vector3(0.0, 0.0, 20.0));  // a correction upwards, held to the end
  while (controller_->mode() == Mode::kExecute) stepOnce();
  // The hand is still on the flange: the release waits for it to let go.
  EXPECT_EQ(controller_->mode(), Mode::kWaitRelease);
  EXPECT_TRUE(out_.gripper_closed);
  run(0.3);
  plant_->push(0, core::Vector3::Zero());
  run(0.4);
  ASSERT_TRUE(controller_->releaseSet());
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_FALSE(out_.gripper_closed);
  const core::Vector3 release = controller_->release();
  std::vector<kitt::demonstration_t> demos;
  takeDemonstrations(*controller_, demos);
  ASSERT_EQ(demos.size(), 1u);  // the refinement of the corrected run
  EXPECT_EQ(demos[0].kind, kitt::demonstration_t::KIND_REFINEMENT);
  // The next execution (no refined version came here) ends at the primitive's end, not at the
  // release: with an end offset it would end there, centimetres higher.
  const core::Vector3 grasp = controller_->grasp();
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 3)), CommandResult::kOk);
  settleTare();
  while (controller_->mode() == Mode::kExecute) stepOnce();
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_GT(release.z() - plant_->flange().z(), 0.01);
  EXPECT_NEAR((plant_->flange() - grasp).x(), 0.05, 2e-3);
  EXPECT_NEAR(plant_->flange().z(), grasp.z(), 2e-3);
}

TEST_F(ControllerTest, BadStatusHoldsTheLastCommandAndFaultsWhenPersistent) {
  make();
  executeLine(core::Vector3(0.1, 0.0, 0.0), 2.0);
  run(0.5);
  const core::JointVector last = out_.command.q;
  ControllerOutput held;
  EXPECT_EQ(controller_->holdStep(123456, held), StepStatus::kHeld);
  EXPECT_EQ(held.command.utime, 123456);
  EXPECT_TRUE(held.command.has_position);
  EXPECT_EQ((held.command.q - last).norm(), 0.0);
  EXPECT_EQ(controller_->counters().rejected_inputs, 1);
  EXPECT_EQ(controller_->mode(), Mode::kExecute);
  for (int k = 0; k < 10; ++k) controller_->holdStep(123457 + k, held);
  EXPECT_EQ(controller_->mode(), Mode::kFault);
  // A fresh controller has nothing to hold.
  Controller fresh(model_, defaultParams(7));
  EXPECT_EQ(fresh.holdStep(1, held), StepStatus::kUninitialized);
}

TEST_F(ControllerTest, CommandsAreBoundedByVelocityAndPositionLimits) {
  ControllerParams p = defaultParams(7);
  p.c = 0.5;  // absurd compliance: 60 N would ask for 30 m/s, the limits must bind
  Eigen::VectorXd q = startQ();
  q(0) = model_.jointLimits(0).upper - 0.03;
  make(p, q);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::TEACH, 1)), CommandResult::kOk);
  settleTare();
  const core::JointVector vmax = model_.velocityLimits() * p.velocity_scale;
  core::JointVector previous = out_.command.q;
  bool limited = false;
  for (int k = 0; k < 1500; ++k) {
    const core::Vector3 tangent = plant_->flange().cross(core::Vector3::UnitZ()).normalized();
    plant_->push(7, -60.0 * tangent + core::Vector3(0.0, 0.0, 30.0 * std::sin(k * 0.01)));
    stepOnce();
    const core::JointVector step = out_.command.q - previous;
    for (int j = 0; j < 7; ++j) {
      ASSERT_LE(std::abs(step(j)), vmax(j) * 1e-3 + 1e-12);
      ASSERT_LE(out_.command.q(j), model_.jointLimits(j).upper - p.position_margin + 1e-12);
      ASSERT_GE(out_.command.q(j), model_.jointLimits(j).lower + p.position_margin - 1e-12);
    }
    limited = limited || out_.limited;
    previous = out_.command.q;
  }
  EXPECT_TRUE(limited);
  // Joint A1 was driven into its limit margin and stopped there.
  EXPECT_NEAR(out_.command.q(0), model_.jointLimits(0).upper - p.position_margin, 1e-9);
  EXPECT_GT(controller_->counters().limited_steps, 0);
}

// SET_PARAMS sets the controller's names all or nothing and leaves the others (the learner's, or
// no one's: kitt-teach reports those) alone; a refusal names the parameter, its value and limit.
TEST_F(ControllerTest, SetParamsAppliesItsOwnNamesAndRefusesInconsistentOnes) {
  make();
  std::string why;
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(1, {{"fi", 3.0}, {"fs", 30.0}}), &why), CommandResult::kOk);
  EXPECT_EQ(controller_->params().fi, 3.0);
  EXPECT_EQ(controller_->params().fs, 30.0);
  EXPECT_NE(why.find("fi = 3"), std::string::npos) << why;
  EXPECT_EQ(controller_->lastCommandSequence(), 1);
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(2, {{"fi", 4.0}, {"eta", 0.3}})), CommandResult::kOk);
  EXPECT_EQ(controller_->params().fi, 4.0);
  EXPECT_EQ(ownParams(controller_->params(), {CommandKind::kSetParams, 2, "", {{"fi", 4.0}, {"eta", 0.3}}}),
            std::vector<std::string>{"fi"});
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(3, {{"eta", 0.3}}), &why), CommandResult::kIgnored);
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(4, {{"fs", 2.0}}), &why), CommandResult::kBadParam);
  EXPECT_NE(why.find("'fs' = 2: expected fs >= fi"), std::string::npos) << why;
  EXPECT_EQ(controller_->params().fs, 30.0);  // nothing applied
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(5, {{"ttc_pole", -1.0}, {"fi", 1.0}}), &why), CommandResult::kBadParam);
  EXPECT_NE(why.find("'ttc_pole' = -1: expected a finite value > 0"), std::string::npos) << why;
  EXPECT_EQ(controller_->params().fi, 4.0);  // all or nothing
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(6, {{"touch_targets", 0.5}}), &why), CommandResult::kBadParam);
  EXPECT_NE(why.find("'touch_targets' = 0.5: expected 0 or 1"), std::string::npos) << why;
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(7, {{"contact_threshold_3", 0.9}})), CommandResult::kOk);
  EXPECT_EQ(controller_->params().force.torque_threshold(3), 0.9);
  // Joint 9 does not exist on the LWR: not a parameter of this controller.
  EXPECT_EQ(applyCommand(*controller_, testing::setParams(8, {{"contact_threshold_9", 0.9}})), CommandResult::kIgnored);
  EXPECT_EQ(controller_->counters().rejected_commands, 3);
  EXPECT_EQ(controller_->lastCommandSequence(), 7);
  // EXECUTE without an "ee" primitive is refused, and says so.
  EXPECT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 9), &why), CommandResult::kRejected);
  EXPECT_NE(why.find("no version of primitive 'ee'"), std::string::npos) << why;
  EXPECT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 10, "no_such_primitive"), &why),
            CommandResult::kRejected);
  EXPECT_NE(why.find("unknown primitive 'no_such_primitive'"), std::string::npos) << why;
  EXPECT_EQ(applyCommand(*controller_, testing::command(T::RECORD_START, 11), &why), CommandResult::kRejected);
  EXPECT_NE(why.find("mode IDLE forbids RECORD_START"), std::string::npos) << why;
}

TEST_F(ControllerTest, RejectsMalformedPrimitives) {
  make();
  const core::Vector3 a = plant_->flange();
  kitt::primitive_t p = linePrimitive(a, a, 1.0);
  p.position[3][1] = std::nan("");
  EXPECT_FALSE(setPrimitive(*controller_, p));
  p = linePrimitive(a, a, 1.0);
  p.num_samples += 1;
  EXPECT_FALSE(setPrimitive(*controller_, p));
  p = linePrimitive(a, a, 1.0, "no_such_link");
  EXPECT_FALSE(setPrimitive(*controller_, p));
  p = linePrimitive(a, a, 1.0);
  p.dim = 2;
  EXPECT_FALSE(setPrimitive(*controller_, p));
  EXPECT_EQ(controller_->counters().rejected_primitives, 4);
}

// Found by fuzz/lcm_messages_fuzz: a primitive with finite but absurd values (1e303 m) made the
// task velocity overflow to NaN, which passed every limit (std::max and the comparisons ignore
// NaN) and was integrated into the command: NaN positions from then on, also after the
// execution.
TEST_F(ControllerTest, AnOverflowingPrimitiveNeverMakesTheCommandNonFinite) {
  make();
  const core::Vector3 a = plant_->flange();
  kitt::primitive_t p = linePrimitive(a, a + core::Vector3(0.05, 0.0, 0.0), 0.2);
  p.position[1] = {-1.9e303, 3e142, 0.0};
  p.velocity[0] = {6.9e274, 0.0, 0.01};
  ASSERT_TRUE(setPrimitive(*controller_, p));
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 1)), CommandResult::kOk);
  for (int k = 0; k < 1500; ++k) {
    stepOnce();
    ASSERT_TRUE(out_.command.q.allFinite()) << "step " << k;
    ASSERT_TRUE(core::withinPositionLimits(model_, out_.command.q)) << "step " << k;
  }
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_GT(controller_->counters().limited_steps, 0);
}

kitt::teach_command_t impedanceExecute(int32_t sequence) {
  kitt::teach_command_t c = testing::command(kitt::teach_command_t::EXECUTE, sequence);
  c.param_names = {"impedance"};
  c.param_values = {1.0};
  c.num_params = 1;
  return c;
}

TEST_F(ControllerTest, ImpedanceModeSendsTorquesOnly) {
  make();
  const core::Vector3 a = plant_->flange();
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + core::Vector3(0.05, 0, 0), 1.0)));
  ASSERT_EQ(applyCommand(*controller_, impedanceExecute(2)), CommandResult::kOk);
  run(0.5);
  EXPECT_EQ(out_.mode, Mode::kImpedance);
  EXPECT_TRUE(out_.command.has_torque);
  EXPECT_FALSE(out_.command.has_position);
  EXPECT_GT(out_.command.tau.norm(), 0.0);  // the spring pulls towards the moving reference
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::STOP, 3)), CommandResult::kOk);
  stepOnce();
  EXPECT_TRUE(out_.command.has_position);
}

// An impedance run ends when its primitive does, like a TTC execution (it used to run on at
// the last reference for good): the controller is IDLE and holds the arm by position where it
// is, and a new command is taken.
TEST_F(ControllerTest, ImpedanceRunEndsWithThePrimitiveAndHoldsByPosition) {
  make();
  const core::Vector3 a = plant_->flange();
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + core::Vector3(0.05, 0, 0), 1.0)));
  ASSERT_EQ(applyCommand(*controller_, impedanceExecute(2)), CommandResult::kOk);
  run(0.9);
  EXPECT_EQ(out_.mode, Mode::kImpedance);
  EXPECT_GT(out_.execution_time, 0.5);
  run(0.2);
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_TRUE(out_.command.has_position);
  EXPECT_FALSE(out_.command.has_torque);
  EXPECT_LT((out_.command.q - plant_->status().q).norm(), 1e-9);  // held where the arm is
  EXPECT_EQ(applyCommand(*controller_, testing::command(T::HOME, 3)), CommandResult::kOk);
}

TEST_F(ControllerTest, HomeMovesToTheHomePose) {
  ControllerParams p = defaultParams(7);
  p.home = homeQ();
  make(p);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::HOME, 1)), CommandResult::kOk);
  run(3.0);
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_LT((out_.command.q - homeQ()).norm(), 1e-6);
}

// The step does not allocate: a whole execution with pushes across fi and fs (stack switches,
// mid-transition reversals), the null-space primitive, teach mode and bad inputs.
TEST_F(ControllerTest, StepDoesNotAllocate) {
  make();
  const core::Vector3 a = plant_->flange();
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + core::Vector3(0.05, 0.05, 0), 6.0)));
  const core::Vector3 e = plant_->point(4);
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(e, e, 6.0, "link_4")));
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 1)), CommandResult::kOk);
  ControllerOutput held;
  test::AllocationCounter counter;
  for (int k = 0; k < 6000; ++k) {
    const double f = 25.0 * std::abs(std::sin(k * 0.002));
    plant_->push(k % 2000 < 1000 ? 7 : 4, core::Vector3(0.0, f, 0.3 * f));
    if (k % 997 == 0) controller_->holdStep(plant_->status().utime, held);
    stepOnce();
  }
  EXPECT_EQ(counter.allocations(), 0);
  EXPECT_GT(controller_->counters().steps, 6000);
}

// The same through grasp and release taught by touch: the waits, the touches that end them, the
// gripper's changes and the run between them.
TEST_F(ControllerTest, StepDoesNotAllocateThroughGraspAndRelease) {
  make();
  ASSERT_EQ(applyCommand(*controller_, testing::setParams(1, {{"touch_targets", 1}})), CommandResult::kOk);
  const core::Vector3 a = plant_->flange();
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + core::Vector3(0.05, 0.0, 0.0), 2.0)));
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 2)), CommandResult::kOk);
  test::AllocationCounter counter;
  for (int k = 0; k < 8000; ++k) {
    const bool touch = (k >= 400 && k < 900) || (k >= 5000 && k < 5500);
    plant_->push(touch ? 7 : 0, touch ? core::Vector3(0.0, 12.0, 0.0) : core::Vector3::Zero());
    stepOnce();
  }
  EXPECT_EQ(counter.allocations(), 0);
  EXPECT_TRUE(controller_->graspSet());
  EXPECT_TRUE(controller_->releaseSet());
  EXPECT_EQ(controller_->mode(), Mode::kIdle);
  EXPECT_EQ(out_.gripper_changes, 2);  // closed at the grasp, open at the release
}

// Joint impedance output (params.joint_impedance, for kitt-fri in strategy 30): off by default;
// on, the tare and idle run at the execute stiffness, hand guiding at the teach stiffness with
// the set-point on the measured arm (the admittance does not move it), and the step stays
// allocation-free.
TEST_F(ControllerTest, JointImpedanceOutputLowersTheStiffnessForHandGuidingOnly) {
  make();
  EXPECT_FALSE(out_.impedance);
  ControllerParams p = defaultParams(7);
  p.joint_impedance = true;
  p.teach_stiffness = 0.0;
  p.teach_damping = 0.3;
  make(p);
  EXPECT_TRUE(out_.impedance);
  EXPECT_EQ(out_.stiffness, p.execute_stiffness);
  EXPECT_EQ(out_.damping, p.execute_damping);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::TEACH, 1)), CommandResult::kOk);
  stepOnce();
  EXPECT_TRUE(controller_->state().tasks.tare.active);
  EXPECT_EQ(out_.stiffness, p.execute_stiffness) << "the tare holds the arm";
  settleTare();
  test::AllocationCounter counter;
  for (int k = 0; k < 500; ++k) {
    plant_->push(7, core::Vector3(0.0, 12.0, 0.0));
    stepOnce();
    ASSERT_EQ(out_.stiffness, 0.0);
    ASSERT_EQ(out_.damping, 0.3);
    // The set-point is the measured arm: the admittance's q_dot is not integrated.
    ASSERT_LT((out_.command.q - plant_->status().q).cwiseAbs().maxCoeff(), 1e-12);
  }
  EXPECT_EQ(counter.allocations(), 0);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::STOP, 2)), CommandResult::kOk);
  plant_->push(0, core::Vector3::Zero());
  stepOnce();
  EXPECT_EQ(out_.stiffness, p.execute_stiffness);
  p.teach_damping = 1.5;
  KITT_EXPECT_THROW_MSG(validate(p, 7), "teach_damping");
}

// The tare (controller/README.md, "Tare"): a constant bias on every joint's tau_ext far above the
// contact thresholds, plus white noise, is measured while the arm is held at TEACH; from then on
// nothing is a contact and the arm stays where it is, while a real push is still felt.
TEST_F(ControllerTest, TheTareRemovesABiasAndTheNoiseSetsTheThresholds) {
  make();
  core::JointVector bias(7);
  bias << 1.5, -1.2, 0.9, -0.8, 0.6, -0.5, 0.45;  // every joint 1.5 .. 2 x its threshold
  const double sigma = 0.08;
  plant_->sensorErrors(bias, sigma, 7);
  const ControllerParams& p = controller_->params();
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::TEACH, 1)), CommandResult::kOk);
  const core::Vector3 before = plant_->flange();
  int taring_steps = 0;
  while (controller_->state().tasks.tare.active && taring_steps < 5000) {
    stepOnce();
    ++taring_steps;
    EXPECT_FALSE(out_.contact.in_contact);
  }
  const Tare& tare = controller_->state().tasks.tare;
  EXPECT_EQ(taring_steps, 200);  // tare_time at 1 ms steps
  EXPECT_EQ(tare.count, 1);
  stepOnce();  // the thresholds in force are set at the start of each step
  // The mean of 200 samples: within 4 standard errors of the bias; the noise within 20 %.
  for (int j = 0; j < 7; ++j) {
    EXPECT_NEAR(tare.bias(j), bias(j), 4.0 * sigma / std::sqrt(200.0)) << "joint " << j;
    EXPECT_NEAR(tare.sigma(j), sigma, 0.2 * sigma) << "joint " << j;
    const double expected = std::max(p.force.torque_threshold(j), p.tare_sigmas * tare.sigma(j));
    EXPECT_EQ(controller_->state().tasks.force.torque_threshold(j), expected);
  }
  // Wrist thresholds (0.25 Nm) are below 6 sigma = 0.48 Nm: raised; A1 (1 Nm) is not.
  EXPECT_GT(controller_->state().tasks.force.torque_threshold(6), 0.4);
  EXPECT_EQ(controller_->state().tasks.force.torque_threshold(0), 1.0);
  int phantom = 0;
  for (int k = 0; k < 3000; ++k) {
    stepOnce();
    if (out_.contact.in_contact) ++phantom;
  }
  EXPECT_EQ(phantom, 0);
  EXPECT_LT((plant_->flange() - before).norm(), 1e-9);  // nobody touches: the arm stays
  plant_->push(7, core::Vector3(10.0, 0.0, 0.0));
  run(0.5);
  EXPECT_TRUE(out_.contact.in_contact);
  EXPECT_GT(plant_->flange().x() - before.x(), 0.01);  // dragged by the human
}

// Issue 18, item 4: a push on the flange too short to teach anything (0.3 s, below
// min_correction_time) moves the end-effector reference; once the contact has been over for
// offset_release_time the reference returns to the primitive, and the execution ends on it. A
// push long enough to teach keeps the shift to the end (the refinement records it); with
// ee_offset_return off a short push does too (the check can fail).
class OffsetReturn : public ControllerTest {
 protected:
  // Executes a 5 s line with a 25 N flange push of @p push_s from 1 s on; returns the largest
  // and the final distance of the flange to the primitive's own reference, m.
  std::pair<double, double> run(const ControllerParams& params, double push_s) {
    make(params);
    executeLine(core::Vector3(0.0, 0.1, -0.05), 5.0);
    double worst = 0.0;
    while (controller_->mode() == Mode::kExecute) {
      const double t = out_.execution_time;
      plant_->push(t >= 1.0 && t < 1.0 + push_s ? 7 : 0, core::Vector3(25.0, 0.0, 0.0));
      stepOnce();
      worst = std::max(worst, out_.ee_primitive_error);
      last_ = out_.ee_primitive_error;
    }
    return {worst, last_};
  }
  double last_ = 0.0;
};

TEST_F(OffsetReturn, AShortPushThatTeachesNothingReturnsToThePrimitive) {
  const auto [worst, end] = run(defaultParams(7), 0.3);
  std::printf("0.3 s push: %.1f mm off the primitive at most, %.3f mm at the end\n", worst * 1e3,
              end * 1e3);
  EXPECT_GT(worst, 0.005);  // the push moved the flange
  EXPECT_LT(end, 1e-4);     // and the execution ends on the primitive
  EXPECT_FALSE(out_.demonstrations_ready);
  std::vector<kitt::demonstration_t> demos;
  takeDemonstrations(*controller_, demos);
  EXPECT_TRUE(demos.empty());
}

TEST_F(OffsetReturn, WithoutTheReturnAShortPushStaysShifted) {
  ControllerParams p = defaultParams(7);
  p.ee_offset_return = false;
  const auto [worst, end] = run(p, 0.3);
  EXPECT_GT(end, 0.5 * worst);
}

TEST_F(OffsetReturn, APushThatTeachesKeepsItsShiftToTheEnd) {
  const auto [worst, end] = run(defaultParams(7), 1.2);
  std::printf("1.2 s push: %.1f mm off the primitive at most, %.1f mm at the end\n", worst * 1e3,
              end * 1e3);
  EXPECT_GT(end, 0.5 * worst);
  std::vector<kitt::demonstration_t> demos;
  takeDemonstrations(*controller_, demos);
  ASSERT_EQ(demos.size(), 1u);
  EXPECT_EQ(demos[0].primitive, "ee");
}

// A hand on the arm during the tare is not a bias: a 20 N push on the flange (about 10 Nm at the
// shoulder, above tare_max_bias) keeps the tare waiting; once the hand is off it completes with
// the sensor's bias, and the next push is felt in full.
TEST_F(ControllerTest, AHandOnTheArmDuringTheTareIsNotTakenForBias) {
  make();
  core::JointVector bias = core::JointVector::Constant(7, 0.3);
  plant_->sensorErrors(bias, 0.0);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::TEACH, 1)), CommandResult::kOk);
  plant_->push(7, core::Vector3(0.0, 20.0, 0.0));
  run(0.5);
  EXPECT_TRUE(controller_->state().tasks.tare.active);  // still waiting for hands off
  EXPECT_FALSE(out_.contact.in_contact);                // and nothing moves meanwhile
  plant_->push(0, core::Vector3::Zero());
  settleTare();
  const Tare& tare = controller_->state().tasks.tare;
  EXPECT_EQ(tare.count, 1);
  EXPECT_TRUE(tare.bias.isApprox(bias, 1e-12));
  plant_->push(7, core::Vector3(0.0, 20.0, 0.0));
  run(0.05);
  EXPECT_NEAR(out_.contact.f_W.y(), 20.0, 0.5);
}

// Without the tare (tare_time 0, the controller before issue 18) the same bias is a contact in
// every step and drags the arm: the check above can fail.
TEST_F(ControllerTest, WithoutTheTareABiasIsAPhantomContact) {
  ControllerParams params = defaultParams(7);
  params.tare_time = 0.0;
  make(params);
  core::JointVector bias(7);
  bias << 1.5, -1.2, 0.9, -0.8, 0.6, -0.5, 0.45;
  plant_->sensorErrors(bias, 0.08, 7);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::TEACH, 1)), CommandResult::kOk);
  EXPECT_FALSE(controller_->state().tasks.tare.active);
  const core::Vector3 before = plant_->flange();
  int phantom = 0;
  for (int k = 0; k < 3000; ++k) {
    stepOnce();
    if (out_.contact.in_contact) ++phantom;
  }
  EXPECT_EQ(phantom, 3000);
  EXPECT_GT((plant_->flange() - before).norm(), 0.01);
}

// A tare needs the arm still: motion restarts its window, and with no still window within
// tare_max_wait the command goes on with the previous tare (counted, bias kept). An execution
// tares as well, and STOP cuts a tare short.
TEST_F(ControllerTest, ATareWaitsForStillnessAndGivesUpAfterItsLongestWait) {
  make();
  const ControllerParams& p = controller_->params();
  core::JointVector bias = core::JointVector::Constant(7, 0.7);
  plant_->sensorErrors(bias, 0.0);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::TEACH, 1)), CommandResult::kOk);
  settleTare();
  EXPECT_EQ(controller_->state().tasks.tare.count, 1);
  EXPECT_TRUE(controller_->state().tasks.tare.bias.isApprox(bias, 1e-12));
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::STOP, 2)), CommandResult::kOk);
  // A line primitive; EXECUTE tares again, but the arm keeps being pushed (it moves).
  const core::Vector3 a = plant_->flange();
  ASSERT_TRUE(setPrimitive(*controller_, linePrimitive(a, a + core::Vector3(0.0, 0.05, 0.0), 1.0)));
  plant_->sensorErrors(core::JointVector::Constant(7, 0.9), 0.0);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 3)), CommandResult::kOk);
  ASSERT_TRUE(controller_->state().tasks.tare.active);
  const int wait_steps = static_cast<int>(std::lround(p.tare_max_wait * 1000));
  core::JointVector q = plant_->status().q;
  for (int k = 0; k < wait_steps + 5 && controller_->state().tasks.tare.active; ++k) {
    // The arm shaken by someone: 0.05 rad/s on A1 (above tare_rest_speed), every step.
    core::JointCommand c;
    c.resize(7);
    q(0) += (k % 200 < 100 ? 1.0 : -1.0) * 0.05e-3;
    c.q = q;
    c.has_position = true;
    controller_->step(plant_->status(), out_);
    plant_->apply(c);
  }
  const Tare& tare = controller_->state().tasks.tare;
  EXPECT_FALSE(tare.active);
  EXPECT_EQ(tare.failures, 1);
  EXPECT_EQ(tare.count, 1);
  EXPECT_TRUE(tare.bias.isApprox(bias, 1e-12));  // the previous tare stays
  EXPECT_EQ(controller_->mode(), Mode::kExecute);  // and the execution goes on
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::STOP, 4)), CommandResult::kOk);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::EXECUTE, 5)), CommandResult::kOk);
  run(0.1);
  ASSERT_EQ(applyCommand(*controller_, testing::command(T::STOP, 6)), CommandResult::kOk);
  EXPECT_FALSE(controller_->state().tasks.tare.active);  // cut short: neither done nor failed
  EXPECT_EQ(tare.count, 1);
  EXPECT_EQ(tare.failures, 1);
}

TEST(ControllerParamsFile, LoadsTheShippedConfigAndRejectsUnknownKeys) {
  const ControllerParams p = loadParams(test::sourcePath("robots/controller.yaml"), 7);
  EXPECT_EQ(p.fi, 5.0);
  EXPECT_EQ(p.fs, 15.0);
  EXPECT_EQ(p.c, 0.005);
  const std::string bad = std::string(::testing::TempDir()) + "/bad_controller.yaml";
  std::FILE* f = std::fopen(bad.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fputs("fi: 5\nfrobnicate: 2\n", f);
  std::fclose(f);
  KITT_EXPECT_THROW_MSG(loadParams(bad, 7), "unknown key 'frobnicate'");
  f = std::fopen(bad.c_str(), "w");
  std::fputs("fi: 20\nfs: 10\n", f);
  std::fclose(f);
  KITT_EXPECT_THROW_MSG(loadParams(bad, 7), "'fs' = 10: expected fs >= fi");
  f = std::fopen(bad.c_str(), "w");
  std::fputs("contact_thresholds: [1, 2]\n", f);
  std::fclose(f);
  KITT_EXPECT_THROW_MSG(loadParams(bad, 7), "'contact_thresholds' has 2 values, expected 7");
}

}  // namespace
}  // namespace kitt::controller
