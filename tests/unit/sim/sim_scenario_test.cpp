// Scenarios and the simulated human: parsing and its errors, the example files, distances
// (segments, obstacles, link capsules), start conditions, escalation past 5 N and 15 N when the
// robot does not follow, reaching the target when it does, and pushing away from an obstacle.

#include <gtest/gtest.h>

#include <cmath>
#include <utility>

#include "kitt/sim/scenario.hpp"
#include "kitt/sim/simulator.hpp"
#include "kitt/test/sim_test_util.hpp"

namespace kitt::sim {
namespace {

using core::JointVector;
using core::Vector3;
using testing::lwrHome;
using testing::lwrModel;
using testing::positionInput;
using testing::torqueInput;

class SimScenario : public ::testing::Test {
 protected:
  core::KinematicModel model_ = lwrModel();
};

TEST_F(SimScenario, ExampleFilesLoad) {
  for (const char* f : {"scenarios/sim_ee_refinement.yaml", "scenarios/sim_elbow_obstacle.yaml"}) {
    const Scenario s = loadScenario(test::sourcePath(f), model_);
    EXPECT_FALSE(s.interactions.empty()) << f;
    for (const Interaction& it : s.interactions) EXPECT_GE(it.body, 1);
  }
  const Scenario s = loadScenario(test::sourcePath("scenarios/sim_elbow_obstacle.yaml"), model_);
  ASSERT_EQ(s.obstacles.size(), 2U);
  EXPECT_EQ(s.obstacles[0].kind, Obstacle::Kind::kCapsule);
  EXPECT_EQ(s.obstacles[1].kind, Obstacle::Kind::kSphere);
  EXPECT_EQ(s.interactions[0].intent, Interaction::Intent::kPushAway);
  EXPECT_EQ(s.interactions[0].start, Interaction::Start::kNear);
}

TEST_F(SimScenario, ErrorsNameTheFieldAndTheValue) {
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_9\n    start: {time: 1}\n"
                                      "    pull: {target: [0, 0, 0]}\n",
                                      model_, "s.yaml"),
                        "s.yaml: interactions[0].link: 'link_9' is not on the chain");
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_3\n    start: {time: 1}\n"
                                      "    push_away: {obstacle: wall}\n",
                                      model_, "s.yaml"),
                        "interactions[0].push_away.obstacle: no obstacle named 'wall'");
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_3\n    start: {time: soon}\n"
                                      "    pull: {target: [0, 0, 0]}\n",
                                      model_, "s.yaml"),
                        "interactions[0].start.time: expected a number, got 'soon'");
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_3\n    start: {time: 1}\n"
                                      "    pull: {target: [0, 0]}\n",
                                      model_, "s.yaml"),
                        "interactions[0].pull.target: expected [x, y, z]");
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_3\n    start: {time: 1}\n"
                                      "    pull: {target: [0, 0, 0]}\n    force: {initial: 10, max: 5}\n",
                                      model_, "s.yaml"),
                        "interactions[0].force.max: expected >= initial");
  KITT_EXPECT_THROW_MSG(parseScenario("obstacles:\n  - name: a\n    sphere: {center: [0, 0, 0], radius: -1}\n",
                                      model_, "s.yaml"),
                        "obstacles[0].sphere.radius: expected > 0");
  KITT_EXPECT_THROW_MSG(parseScenario("obstacle: []\n", model_, "s.yaml"), "obstacle: unknown key");
  KITT_EXPECT_THROW_MSG(parseScenario("a: [", model_, "s.yaml"), "not valid YAML");
  KITT_EXPECT_THROW_MSG(loadScenario("/nonexistent/x.yaml", model_), "cannot be read");
  EXPECT_TRUE(parseScenario("", model_).interactions.empty());
}

// Found by fuzz/sim_scenario_fuzz: finite but absurd numbers (stiffness 1e300, a target at
// 1e300 m) made the hand's force K (x - p) infinite and the saturated force NaN.
TEST_F(SimScenario, NumbersAreBoundedSoTheHandsForceStaysFinite) {
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_7\n    start: {time: 0}\n"
                                      "    pull: {target: [0, 0, 1]}\n    stiffness: 1e300\n",
                                      model_, "f.yaml"),
                        "f.yaml: interactions[0].stiffness: expected a magnitude <= 1e6, got '1e300'");
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_7\n    start: {time: 0}\n"
                                      "    pull: {target: [-2e6, 0, 1]}\n",
                                      model_, "f.yaml"),
                        "interactions[0].pull.target[0]: expected a magnitude <= 1e6");
  // The largest accepted values give a finite force, saturated at force.max.
  const Scenario sc = parseScenario(R"(
interactions:
  - link: link_7
    start: {time: 0}
    pull: {target: [1e6, -1e6, 1e6]}
    stiffness: 1e6
    damping: 1e6
    integral: 1e6
    force: {initial: 1e6, max: 1e6, rate: 1e6}
    end: {duration: 1e6}
)", model_, "inline");
  HumanModel human;
  human.reset(sc);
  for (int k = 0; k < 100; ++k) {
    const double t = 0.01 * k;
    armInteractions(sc, human, t);
    Vector3 target;
    const Vector3 f = humanStep(sc, 0, human.states[0], t, 0.01, Vector3(-0.5, 0.1, 0.4),
                                Vector3(1.0, -1.0, 0.5), target);
    ASSERT_TRUE(f.allFinite()) << k;
    EXPECT_LE(f.norm(), 1e6 * (1.0 + 1e-12));
  }
}

TEST_F(SimScenario, SegmentAndObstacleDistances) {
  // Crossing segments 0.5 apart, parallel overlapping segments, end point to end point.
  EXPECT_NEAR(segmentSegmentDistance(Vector3(-1, 0, 0), Vector3(1, 0, 0), Vector3(0, -1, 0.5),
                                     Vector3(0, 1, 0.5)),
              0.5, 1e-12);
  EXPECT_NEAR(segmentSegmentDistance(Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(0.5, 0.3, 0),
                                     Vector3(2, 0.3, 0)),
              0.3, 1e-12);
  EXPECT_NEAR(segmentSegmentDistance(Vector3(0, 0, 0), Vector3(1, 0, 0), Vector3(2, 1, 0),
                                     Vector3(3, 1, 0)),
              std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(segmentSegmentDistance(Vector3(0, 0, 0), Vector3(0, 0, 0), Vector3(1, 0, 0),
                                     Vector3(1, 0, 0)),
              1.0, 1e-12);
  Obstacle sphere{"s", Obstacle::Kind::kSphere, Vector3(1, 0, 0), Vector3(1, 0, 0), 0.2};
  EXPECT_NEAR(pointObstacleDistance(Vector3(0, 0, 0), sphere), 0.8, 1e-12);
  EXPECT_NEAR(pointObstacleDistance(Vector3(1, 0.1, 0), sphere), -0.1, 1e-12);
  Obstacle capsule{"c", Obstacle::Kind::kCapsule, Vector3(0, 0, 0), Vector3(0, 0, 1), 0.1};
  EXPECT_NEAR(capsuleObstacleDistance(Vector3(0.5, -1, 0.5), Vector3(0.5, 1, 0.5), 0.05, capsule),
              0.35, 1e-12);
}

TEST_F(SimScenario, LinkCapsuleDistanceToAnObstacle) {
  // A sphere 0.3 m beside the elbow joint (A4 origin = start of body 4's segment).
  core::KinematicData kin(model_);
  core::forwardKinematics(model_, kin, lwrHome());
  const Vector3 elbow = kin.p_WJ[3];
  Scenario sc;
  sc.obstacles.push_back({"s", Obstacle::Kind::kSphere, elbow + Vector3(0, 0.3, 0),
                          elbow + Vector3(0, 0.3, 0), 0.05});
  Simulator sim(model_, lwrHome(), SimParams{}, sc);
  // Bodies 3 and 4 both end/start at the elbow, and nothing of the arm is closer (the arm lies
  // in the x-z plane at home), so their capsules are 0.3 - 0.05 - 0.06 from the sphere.
  EXPECT_NEAR(sim.linkObstacleDistance(4, 0), 0.3 - 0.05 - 0.06, 1e-9);
  EXPECT_NEAR(sim.linkObstacleDistance(3, 0), 0.3 - 0.05 - 0.06, 1e-9);
  EXPECT_GT(sim.linkObstacleDistance(1, 0), 0.19);
}

TEST_F(SimScenario, HumanEscalatesPastBothThresholdsWhenTheRobotDoesNotFollow) {
  const Scenario sc = parseScenario(R"(
interactions:
  - link: link_7
    start: {time: 0.3}
    pull: {target: [-0.5, 0.006, 0.027]}
    force: {initial: 3, max: 25, rate: 10}
    progress: {window: 0.2, min: 0.002}
    end: {duration: 5}
)", model_, "inline");
  Simulator sim(model_, lwrHome(), SimParams{}, sc);  // position mode: the robot is stiff
  double t5 = -1.0;
  double t15 = -1.0;
  double f_prev = 0.0;
  double f_max = 0.0;
  while (sim.utime() < 4000000) {
    const SimOutput& out = sim.step(positionInput(sim, lwrHome()));
    const double t = static_cast<double>(out.status.utime) * 1e-6;
    if (t <= 0.3) {  // the step that starts at 0.3 s is the first with the human
      EXPECT_FALSE(out.human.active);
      continue;
    }
    ASSERT_TRUE(out.human.active) << t;
    const double f = out.human.force_W.norm();
    EXPECT_GE(f, f_prev - 1e-9);  // never decreases while the robot does not move
    f_prev = f;
    f_max = std::max(f_max, f);
    if (t5 < 0.0 && f > 5.0) t5 = t;
    if (t15 < 0.0 && f > 15.0) t15 = t;
  }
  // 3 N at start, escalation begins after the first window (0.2 s) at 10 N/s.
  EXPECT_NEAR(t5, 0.3 + 0.2 + 0.2, 0.01);
  EXPECT_NEAR(t15, 0.3 + 0.2 + 1.2, 0.01);
  EXPECT_NEAR(f_max, 25.0, 1e-9);
  // The ground truth external torque is J^T f of this force.
  EXPECT_GT(sim.output().tau_ext_true.cwiseAbs().maxCoeff(), 5.0);
}

TEST_F(SimScenario, HumanReachesTheTargetWhenTheRobotFollows) {
  core::KinematicData kin(model_);
  core::forwardKinematics(model_, kin, lwrHome());
  const Vector3 p0 = core::tipPose(model_, kin).translation();
  const Vector3 target = p0 + Vector3(0.05, 0.05, 0.0);
  Scenario sc;
  Interaction it;
  it.link = "link_7";
  it.start = Interaction::Start::kTime;
  it.start_time = 0.3;
  it.path = {{0.0, target}};
  it.damping = 40.0;
  it.force_initial = 8.0;
  it.force_max = 20.0;
  it.tolerance = 0.01;
  it.duration = 8.0;
  sc.interactions.push_back(it);
  SimParams p;
  p.mode = ControlMode::kTorque;  // zero-stiffness joint impedance: the arm yields
  p.torque_mode_damping = 2.0;
  Simulator sim(model_, lwrHome(), p, sc);
  while (sim.utime() < 8000000 && sim.output().human.completed == 0) {
    sim.step(torqueInput(sim, JointVector::Zero(7)));
  }
  ASSERT_EQ(sim.output().human.completed, 1);
  EXPECT_LT(sim.utime(), 8000000);
  EXPECT_LT((sim.output().X_WT.translation() - target).norm(), 0.011);
  sim.step(torqueInput(sim, JointVector::Zero(7)));
  EXPECT_FALSE(sim.output().human.active);
  EXPECT_LT(sim.output().tau_ext_true.norm(), 1e-12);
}

// A cued interaction waits for its cue (SIM_CUE), however long, and its start time counts
// from the cue; a cue nobody waits for says so.
TEST_F(SimScenario, ACuedInteractionStartsOnlyAfterItsCue) {
  const Scenario sc = parseScenario(R"(
interactions:
  - name: touch
    cue: grasp
    link: link_7
    start: {time: 0.5}
    pull: {target: [-0.4, 0.0, 0.3]}
)", model_, "cue.yaml");
  ASSERT_EQ(sc.interactions[0].cue, "grasp");
  Simulator sim(model_, lwrHome(), SimParams{}, sc);
  for (int k = 0; k < 2000; ++k) sim.step(positionInput(sim, lwrHome()));
  EXPECT_FALSE(sim.output().human.active);
  EXPECT_EQ(sim.cue("release"), 0);
  EXPECT_EQ(sim.cue("grasp"), 1);
  for (int k = 0; k < 490; ++k) sim.step(positionInput(sim, lwrHome()));
  EXPECT_FALSE(sim.output().human.active);  // 0.49 s after the cue
  for (int k = 0; k < 20; ++k) sim.step(positionInput(sim, lwrHome()));
  EXPECT_TRUE(sim.output().human.active);
  KITT_EXPECT_THROW_MSG(parseScenario("interactions:\n  - link: link_7\n    cue: ''\n"
                                      "    start: {time: 1}\n    pull: {target: [0, 0, 1]}\n",
                                      model_, "s.yaml"),
                        "interactions[0].cue: expected a name");
}

// The gripper grasps the part only with the flange within its radius; the part then moves
// with the flange, is put down where the gripper opens, and the feeder lays the next one.
TEST_F(SimScenario, TheGripperCarriesThePartAndTheFeederLaysTheNext) {
  core::KinematicData kin(model_);
  core::forwardKinematics(model_, kin, lwrHome());
  const Vector3 tip = core::tipPose(model_, kin).translation();
  Scenario sc = parseScenario("part: {position: [0, 0, 0], radius: 0.02}\n", model_);
  sc.part.position = tip + Vector3(0.0, 0.0, 0.03);  // 3 cm away: out of reach
  Simulator far(model_, lwrHome(), SimParams{}, sc);
  far.step(positionInput(far, lwrHome()));
  far.setGripper(true);
  EXPECT_FALSE(far.output().gripper.part_held);
  EXPECT_EQ(far.output().gripper.missed_grasps, 1);

  sc.part.position = tip + Vector3(0.0, 0.0, 0.01);
  Simulator sim(model_, lwrHome(), SimParams{}, sc);
  sim.step(positionInput(sim, lwrHome()));
  sim.setGripper(true);
  ASSERT_TRUE(sim.output().gripper.part_held);
  JointVector q = lwrHome();
  q(0) += 0.3;  // carry it: A1 turns
  for (int k = 0; k < 2000; ++k) sim.step(positionInput(sim, q));
  const Vector3 carried = sim.output().gripper.part_W;
  const Vector3 tip_now = sim.output().X_WT.translation();
  EXPECT_GT((carried - sc.part.position).norm(), 0.05);
  EXPECT_NEAR((carried - tip_now).norm(), 0.01, 1e-6);  // held at its grasp offset
  sim.setGripper(false);
  const GripperOutput& g = sim.output().gripper;
  EXPECT_FALSE(g.part_held);
  EXPECT_EQ(g.parts_placed, 1);
  EXPECT_LT((g.last_placed_W - carried).norm(), 1e-12);
  EXPECT_LT((g.part_W - sc.part.position).norm(), 1e-12);  // the feeder's next part
  EXPECT_EQ(g.missed_grasps, 0);
  KITT_EXPECT_THROW_MSG(parseScenario("part: {position: [0, 0, 0], size: 1}\n", model_, "s.yaml"),
                        "part.size: unknown key");
  KITT_EXPECT_THROW_MSG(parseScenario("part: {position: [0, 0, 0], radius: -1}\n", model_, "s.yaml"),
                        "radius");
}

TEST_F(SimScenario, NearObstacleStartAndPushAway) {
  const Scenario sc = loadScenario(test::sourcePath("scenarios/sim_elbow_obstacle.yaml"), model_);
  SimParams p;
  p.mode = ControlMode::kTorque;
  p.torque_mode_damping = 5.0;
  Simulator sim(model_, lwrHome(), p, sc);
  const Obstacle& pole = sc.obstacles[0];
  // Turn A1 so the elbow swings toward the pole, then let the arm be compliant.
  double started_at_distance = -1.0;
  while (sim.utime() < 6000000) {
    JointVector tau = JointVector::Zero(7);
    if (sim.utime() > 250000 && started_at_distance < 0.0) tau(0) = 3.0;
    core::KinematicData kin(model_);
    core::forwardKinematics(model_, kin, sim.output().status.q);
    const double d = pointObstacleDistance(kin.p_WJ[3], pole);
    const SimOutput& out = sim.step(torqueInput(sim, tau));
    if (out.human.active && started_at_distance < 0.0) started_at_distance = d;
    if (out.human.completed == 1) break;
  }
  ASSERT_GT(started_at_distance, 0.0);
  EXPECT_LE(started_at_distance, 0.12 + 1e-3);
  EXPECT_GT(started_at_distance, 0.11);
  ASSERT_EQ(sim.output().human.completed, 1);
  core::KinematicData kin(model_);
  core::forwardKinematics(model_, kin, sim.output().status.q);
  EXPECT_GE(pointObstacleDistance(kin.p_WJ[3], pole), 0.15 - 0.005 - 1e-6);
}

}  // namespace
}  // namespace kitt::sim

namespace kitt::sim {
namespace {

// `after` arms an interaction when the earlier one is done; a `time` start then counts from
// that moment, and a `moving_for` start waits for the point to rest, then move again.
TEST(SimScenarioSequence, AfterChainsInteractionsAndMovingNeedsRestFirst) {
  const core::KinematicModel model = testing::lwrModel();
  const Scenario sc = parseScenario(R"(
interactions:
  - name: first
    link: link_7
    start: {time: 0.2}
    pull: {target: [-0.5, 0.0, 0.3]}
    end: {duration: 0.3}
  - name: second
    after: first
    link: link_7
    start: {time: 0.4}
    pull: {target: [-0.5, 0.0, 0.3]}
    end: {duration: 0.2}
  - name: third
    after: second
    link: link_7
    start: {moving_for: 0.1, speed: 0.01}
    pull: {target: [-0.5, 0.0, 0.3]}
    end: {duration: 0.2}
)", model, "inline");
  ASSERT_EQ(sc.interactions[1].after, 0);
  ASSERT_EQ(sc.interactions[2].after, 1);
  HumanModel human;
  human.reset(sc);
  const double dt = 1e-3;
  const Vector3 p = Vector3(-0.5, 0.0, 0.6);
  Vector3 target;
  double start[3] = {-1, -1, -1};
  double end[3] = {-1, -1, -1};
  for (int step = 0; step < 3000; ++step) {
    const double t = step * dt;
    // The point moves from 1.5 s to 2.0 s (an execution); at rest otherwise.
    const Vector3 v = (t >= 1.5 && t < 2.0) ? Vector3(0.05, 0, 0) : Vector3::Zero();
    armInteractions(sc, human, t);
    for (int k = 0; k < 3; ++k) {
      const InteractionPhase before = human.states[static_cast<size_t>(k)].phase;
      humanStep(sc, k, human.states[static_cast<size_t>(k)], t, dt, p, v, target);
      const InteractionPhase now = human.states[static_cast<size_t>(k)].phase;
      if (before == InteractionPhase::kPending && now == InteractionPhase::kActive) start[k] = t;
      if (before != InteractionPhase::kDone && now == InteractionPhase::kDone) end[k] = t;
    }
  }
  EXPECT_NEAR(start[0], 0.2, 1e-9);
  EXPECT_NEAR(end[0], 0.5, 1e-9);
  EXPECT_NEAR(start[1], 0.5 + 0.001 + 0.4, 2e-3);  // armed the step after the first ended
  // The third is armed when the second ends (~1.1 s) while the point rests, and starts 0.1 s
  // after the point begins to move at 1.5 s.
  EXPECT_NEAR(start[2], 1.6, 2e-3);
  EXPECT_GT(end[2], start[2]);
}

TEST(SimScenarioSequence, AfterMustNameAnEarlierInteraction) {
  const core::KinematicModel model = testing::lwrModel();
  KITT_EXPECT_THROW_MSG(parseScenario(R"(
interactions:
  - name: a
    after: b
    link: link_7
    start: {time: 0}
    pull: {target: [0, 0, 1]}
)", model, "inline"),
                        "interactions[0].after");
}

}  // namespace
}  // namespace kitt::sim

namespace kitt::sim {
namespace {

// Steps the first interaction of @p sc for @p steps ms with the contact point's position and
// velocity from @p motion(t) and returns when it became active (-1: never). @p human keeps the
// final state.
template <class Motion>
double firstStart(const Scenario& sc, HumanModel& human, int steps, Motion motion) {
  human.reset(sc);
  Vector3 target;
  double start = -1.0;
  for (int step = 0; step < steps; ++step) {
    const double t = step * 1e-3;
    const auto [p, v] = motion(t);
    armInteractions(sc, human, t);
    const InteractionPhase before = human.states[0].phase;
    humanStep(sc, 0, human.states[0], t, 1e-3, p, v, target);
    if (before == InteractionPhase::kPending && human.states[0].phase == InteractionPhase::kActive) {
      start = t;
    }
  }
  return start;
}

// With `from`, only a motion that starts from rest near the given point triggers.
TEST(SimScenarioSequence, MovingFromIgnoresMotionsThatStartElsewhere) {
  const core::KinematicModel model = testing::lwrModel();
  const Scenario sc = parseScenario(R"(
interactions:
  - link: link_7
    start: {moving_for: 0.1, speed: 0.01, from: {point: [0, 0, 0], within: 0.02}}
    pull: {target: [0, 0, 1]}
    end: {duration: 0.2}
)", model, "inline");
  HumanModel human;
  // At rest 0.5 m away, moving 0.5-1.0 s (ignored), at rest at the point 1.0-1.5 s (the robot
  // arrived), moving again from 1.5 s.
  const double start = firstStart(sc, human, 3000, [](double t) {
    const Vector3 p = t < 1.0 ? Vector3(0.5, 0, 0) : Vector3(0.005, 0, 0);
    const Vector3 v = ((t >= 0.5 && t < 1.0) || t >= 1.5) ? Vector3(0.05, 0, 0) : Vector3::Zero();
    return std::pair{p, v};
  });
  EXPECT_NEAR(start, 1.6, 2e-3);
}

// `skip: N` lets N motions from rest pass (the human watches N executions), then acts on the
// next one; a skip that is not a whole number is a setup error naming the field.
TEST(SimScenarioSequence, MovingSkipWatchesMotionsFirst) {
  const core::KinematicModel model = testing::lwrModel();
  const Scenario sc = parseScenario(R"(
interactions:
  - link: link_7
    start: {moving_for: 0.1, speed: 0.01, skip: 2}
    pull: {target: [0, 0, 1]}
    end: {duration: 0.2}
)", model, "inline");
  ASSERT_EQ(sc.interactions[0].moving_skip, 2);
  HumanModel human;
  // Three motions of 0.5 s, each from rest: 0.5-1.0 s, 1.5-2.0 s, 2.5-3.0 s.
  const double start = firstStart(sc, human, 4000, [](double t) {
    const bool moving = t >= 0.5 && std::fmod(t, 1.0) >= 0.5;
    return std::pair{Vector3(Vector3::Zero()), moving ? Vector3(0.05, 0, 0) : Vector3::Zero()};
  });
  EXPECT_EQ(human.states[0].motions_skipped, 2);
  EXPECT_NEAR(start, 2.6, 2e-3);
  KITT_EXPECT_THROW_MSG(parseScenario(R"(
interactions:
  - link: link_7
    start: {moving_for: 0.1, skip: 1.5}
    pull: {target: [0, 0, 1]}
)", model, "inline"),
                        "interactions[0].start.skip");
  KITT_EXPECT_THROW_MSG(parseScenario(R"(
interactions:
  - link: link_7
    start: {moving_for: 0.1, skip: 2000}
    pull: {target: [0, 0, 1]}
)", model, "inline"),
                        "interactions[0].start.skip: expected 0..1000");
}

TEST(SimScenarioSequence, PathFromTheGraspPointAndIntegralPush) {
  const core::KinematicModel model = testing::lwrModel();
  const Scenario sc = parseScenario(R"(
interactions:
  - link: link_7
    start: {time: 0.0}
    pull:
      path:
        - {t: 0.0, p: start}
        - {t: 1.0, p: [0.1, 0.2, 0.3]}
    stiffness: 1000
    damping: 0
    integral: 2000
    force: {initial: 30, max: 30, rate: 0}
    end: {tolerance: 0.0001, duration: 5}
)", model, "inline");
  ASSERT_TRUE(sc.interactions[0].path[0].at_start);
  EXPECT_EQ(sc.interactions[0].integral, 2000.0);
  HumanModel human;
  human.reset(sc);
  Vector3 target;
  const Vector3 grasp(0.5, 0.0, 0.0);
  armInteractions(sc, human, 0.0);
  // The path starts where the hand took the point: no force at the first instant.
  Vector3 f = humanStep(sc, 0, human.states[0], 0.0, 1e-3, grasp, Vector3::Zero(), target);
  EXPECT_LT((target - grasp).norm(), 1e-12);
  EXPECT_LT(f.norm(), 1e-9);
  // Half-way along the path at t = 0.5.
  humanStep(sc, 0, human.states[0], 0.5, 1e-3, grasp, Vector3::Zero(), target);
  EXPECT_LT((target - 0.5 * (grasp + Vector3(0.1, 0.2, 0.3))).norm(), 1e-12);
  // A robot that stays 5 mm short of the end makes no progress: the push grows beyond the
  // spring force K e = 5 N, up to the limit.
  const Vector3 stuck = Vector3(0.1, 0.2, 0.3) - Vector3(0.005, 0.0, 0.0);
  double fx = 0.0;
  for (int k = 0; k < 2000; ++k) {
    f = humanStep(sc, 0, human.states[0], 1.0 + k * 1e-3, 1e-3, stuck, Vector3::Zero(), target);
    fx = f.x();
  }
  EXPECT_GT(fx, 10.0);
  EXPECT_LE(f.norm(), 30.0 + 1e-9);
  // Without the integral term the same robot feels the spring only.
  Scenario spring = sc;
  spring.interactions[0].integral = 0.0;
  HumanModel h2;
  h2.reset(spring);
  armInteractions(spring, h2, 0.0);
  humanStep(spring, 0, h2.states[0], 0.0, 1e-3, grasp, Vector3::Zero(), target);
  for (int k = 0; k < 2000; ++k) {
    f = humanStep(spring, 0, h2.states[0], 1.0 + k * 1e-3, 1e-3, stuck, Vector3::Zero(), target);
  }
  EXPECT_NEAR(f.x(), 5.0, 1e-9);
}

// `p: start` with an offset: a pull relative to where the hand took the point.
TEST(SimScenarioSequence, PathOffsetFromTheStart) {
  const core::KinematicModel model = testing::lwrModel();
  const Scenario sc = parseScenario(R"(
interactions:
  - link: link_7
    start: {time: 0.0}
    pull:
      path:
        - {t: 0.0, p: start}
        - {t: 1.0, p: start, offset: [0, 0.05, 0]}
    end: {duration: 5}
)", model, "inline");
  HumanModel human;
  human.reset(sc);
  Vector3 target;
  const Vector3 grasp(0.5, 0.1, 0.2);
  armInteractions(sc, human, 0.0);
  humanStep(sc, 0, human.states[0], 0.0, 1e-3, grasp, Vector3::Zero(), target);
  EXPECT_LT((target - grasp).norm(), 1e-12);
  // The hand's reference moved on; the point it took stays the origin of the offsets.
  humanStep(sc, 0, human.states[0], 2.0, 1e-3, Vector3(0.4, 0.0, 0.0), Vector3::Zero(), target);
  EXPECT_LT((target - (grasp + Vector3(0, 0.05, 0))).norm(), 1e-12);
  KITT_EXPECT_THROW_MSG(parseScenario(R"(
interactions:
  - link: link_7
    start: {time: 0.0}
    pull:
      path:
        - {t: 0.0, p: [0, 0, 1], offset: [0, 0.05, 0]}
)", model, "inline"),
                        "path[0].offset");
}

}  // namespace
}  // namespace kitt::sim
