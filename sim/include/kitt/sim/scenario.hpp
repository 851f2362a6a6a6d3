#pragma once
/// @file
/// Scenario of the simulated world: obstacles (spheres and capsules) and the interactions of the
/// simulated human, loaded from YAML (format: scenarios/README.md), plus the human model that
/// turns an interaction into a force on the robot.
///
/// The human holds a contact point P fixed on a link and acts like a clamped Cartesian
/// spring-damper (a hand pulling the robot):
///   f = sat(K (x_target - p_P) - D v_P + b, f_limit),   b' = K_i (x_target - p_P) (escalating)
/// If the robot does not follow (the distance to the target did not shrink by min_progress over
/// a progress window), the human escalates: f_limit grows at `rate` N/s up to `max`, as the
/// paper's user pushes harder until the robot yields (Saveriano et al. 2015, Sec. V), so a
/// controller's thresholds (e.g. 5 N and 15 N) are crossed naturally.
///
/// Link geometry for distances: each moving body is a capsule of radius link_radius around the
/// segment from its joint's origin to its end point (the next joint's origin, or the tip link's
/// origin for the last body).

#include <string>
#include <vector>

#include "kitt/core/kinematics.hpp"
#include "kitt/core/types.hpp"
#include "kitt/sim/sensing.hpp"

namespace kitt::sim {

/// An obstacle (the robot does not collide with it; it is reported and used by scenarios).
struct Obstacle {
  enum class Kind { kSphere, kCapsule };
  std::string name;
  Kind kind = Kind::kSphere;
  core::Vector3 p0 = core::Vector3::Zero();  ///< sphere centre / capsule axis start, world, m
  core::Vector3 p1 = core::Vector3::Zero();  ///< capsule axis end (= p0 for a sphere), m
  double radius = 0.0;                       ///< m, > 0
};

/// A point of a path the human pulls along: time since the interaction started (s) and
/// position (world, m).
struct Waypoint {
  double t = 0.0;
  core::Vector3 p_W = core::Vector3::Zero();  ///< world, m; with at_start: offset from the start
  /// `p: start`: the contact point where the hand took it, plus p_W (`offset`, default 0).
  bool at_start = false;
};

/// One interaction of the simulated human.
struct Interaction {
  enum class Start { kTime, kNear, kMoving };
  enum class Intent { kPull, kPushAway };

  std::string name;
  std::string link;                           ///< URDF link held
  core::Vector3 p_LP = core::Vector3::Zero();  ///< contact point, link frame, m
  int body = 0;                               ///< resolved model body (1..n)
  core::Vector3 p_BP = core::Vector3::Zero();  ///< contact point, body frame, m

  /// Index of an earlier interaction this one waits for (-1: none). The start condition is
  /// evaluated only once that one is done ("armed"); kTime then counts from its end.
  int after = -1;
  /// A cue (SIM_CUE, sim_cue_t) the interaction waits for besides `after` ("": none): it is
  /// armed once both hold, at the later of the two; kTime then counts from there.
  std::string cue;
  Start start = Start::kTime;
  double start_time = 0.0;       ///< kTime: s after being armed (simulated time if no `after`)
  int start_obstacle = -1;       ///< kNear: obstacle index
  double start_distance = 0.0;   ///< kNear: contact point within this of its surface, m
  double moving_for = 0.0;       ///< kMoving: s after the contact point, having been at rest
                                 ///< since the interaction was armed, first moved
  double moving_speed = 0.005;   ///< kMoving: speed that counts as moving, m/s
  bool moving_from = false;      ///< kMoving: the rest must be within moving_within of moving_at
  core::Vector3 moving_at = core::Vector3::Zero();  ///< kMoving: where the motion starts, world, m
  double moving_within = 0.0;    ///< kMoving: m
  int moving_skip = 0;           ///< kMoving: motions to let pass first (the human watches)

  Intent intent = Intent::kPull;
  std::vector<Waypoint> path;    ///< kPull: target (one point) or timed path
  int away_obstacle = -1;        ///< kPushAway: obstacle index
  double clearance = 0.1;        ///< kPushAway: wanted distance from its surface, m

  double stiffness = 500.0;        ///< K, N/m
  double damping = 20.0;           ///< D, N s/m
  double force_initial = 3.0;      ///< initial force limit, N
  double force_max = 30.0;         ///< escalation bound, N
  double force_rate = 10.0;        ///< escalation rate, N/s
  /// K_i, N/(m s): while the robot does not follow (escalation), the hand's push grows with the
  /// integral of the error (b' = K_i e, |b| <= max), so a robot that holds its own reference a
  /// few mm off is pushed until it yields; while it follows, b relaxes (0.3 s). 0 = a spring.
  double integral = 0.0;
  double progress_window = 0.2;    ///< s
  double progress_min = 0.002;     ///< m of distance reduction per window that counts as following
  double tolerance = 0.01;         ///< reached within this of the (final) target, m
  double duration = 10.0;          ///< longest the interaction lasts, s
};

/// A part for the simulated gripper (scenario `part:` block): it lies at @p position until
/// the gripper closes with the flange within @p radius, then moves with the flange until the
/// gripper opens, and stays where it was put down; a feeder then lays the next part at
/// @p position. The part has no mass or shape in the physics.
struct Part {
  bool present = false;
  core::Vector3 position = core::Vector3::Zero();  ///< where parts are laid, world, m
  double radius = 0.02;                            ///< m, flange origin to the part
};

/// Obstacles, interactions, the part and how realistic the sensing and the hand are.
struct Scenario {
  std::string source;
  std::vector<Obstacle> obstacles;
  std::vector<Interaction> interactions;
  Part part;
  SensingParams sensing;
};

/// Load and validate a scenario file against @p model (links resolved to bodies).
/// @throws core::ConfigError naming the file, the field (e.g. interactions[1].pull.target), the
///   value and what was expected. RT-safe: no.
Scenario loadScenario(const std::string& path, const core::KinematicModel& model);

/// Same from YAML text; @p source names it in errors.
Scenario parseScenario(const std::string& yaml, const core::KinematicModel& model,
                       const std::string& source = "<scenario>");

/// Resolve link names of @p scenario against @p model and check every field.
/// @throws core::ConfigError as loadScenario.
void validateScenario(Scenario& scenario, const core::KinematicModel& model);

/// Distance (m) from point @p p_W to the surface of @p o (negative inside).
double pointObstacleDistance(const core::Vector3& p_W, const Obstacle& o);

/// Distance (m) between the surfaces of a capsule (segment a-b, radius r) and @p o.
double capsuleObstacleDistance(const core::Vector3& a, const core::Vector3& b, double r,
                               const Obstacle& o);

/// Closest distance between segments p0-p1 and q0-q1, m.
double segmentSegmentDistance(const core::Vector3& p0, const core::Vector3& p1,
                              const core::Vector3& q0, const core::Vector3& q1);

/// Phase of an interaction.
enum class InteractionPhase { kPending, kActive, kDone };

/// State of one interaction (plain, copyable).
struct InteractionState {
  InteractionPhase phase = InteractionPhase::kPending;
  bool armed = false;           ///< its `after` interaction (if any) is done, its cue came
  double t_armed = 0.0;         ///< s, when it was armed
  bool cued = false;            ///< its cue (if any) has been received
  double t_cued = 0.0;          ///< s, when
  bool seen_rest = false;       ///< kMoving: the point was at rest after arming
  double t_start = 0.0;         ///< s, when it became active
  double t_end = 0.0;           ///< s, when it ended
  double force_limit = 0.0;     ///< current limit, N
  core::Vector3 start_point_W = core::Vector3::Zero();  ///< contact point at the start, m
  core::Vector3 push_W = core::Vector3::Zero();         ///< integral push b, N
  double moving_since = -1.0;   ///< kMoving: when the point first moved, s (-1: not yet)
  double fast_since = -1.0;     ///< kMoving: start of the current run above moving_speed, s
  int motions_skipped = 0;      ///< kMoving: motions let pass so far
  double window_start = 0.0;    ///< s
  double window_distance = 0.0; ///< distance to target at window start, m
  bool escalating = false;
  bool reached = false;         ///< ended by reaching the target (else by duration)
};

/// What the human does in one step (for SIM_WORLD and tests). One entry per active
/// interaction is applied; the first active one is reported here.
struct HumanOutput {
  bool active = false;
  int interaction = -1;
  int body = 0;
  core::Vector3 point_W = core::Vector3::Zero();
  core::Vector3 target_W = core::Vector3::Zero();
  core::Vector3 force_W = core::Vector3::Zero();
  double force_limit = 0.0;
  int completed = 0;  ///< interactions done so far
};

/// States of every interaction of a scenario (allocated once).
struct HumanModel {
  std::vector<InteractionState> states;
  void reset(const Scenario& scenario);
};

/// Arm pending interactions whose `after` interaction is done and whose cue (if any) has come
/// (at time @p t, s). Call once per step before humanStep. RT-safe: yes.
void armInteractions(const Scenario& scenario, HumanModel& human, double t);

/// A cue named @p name received at time @p t (s): marks every interaction waiting for it.
/// @return how many interactions wait for that cue (0: nobody does). RT-safe: yes.
int cueInteractions(const Scenario& scenario, HumanModel& human, const std::string& name,
                    double t);

/// Advance interaction @p k at time @p t (s) given the contact point's world position and
/// velocity; returns the force on the robot (N, world) and fills @p target_W. An interaction
/// that is not armed stays pending. Handles start conditions, escalation and the end condition.
/// RT-safe: yes.
core::Vector3 humanStep(const Scenario& scenario, int k, InteractionState& state, double t,
                        double dt, const core::Vector3& p_W, const core::Vector3& v_W,
                        core::Vector3& target_W);

/// Same, for a human who reacts late and holds the link away from the point it steers: the
/// decisions (start, reached, following or not, the integral push) use the point as perceived
/// (@p seen_p_W, @p seen_v_W: reaction_delay ago); the spring acts on the point as it is
/// (@p p_W, also where the hand takes it) and the damping on the velocity of the held point
/// (@p v_W). RT-safe: yes.
core::Vector3 humanStep(const Scenario& scenario, int k, InteractionState& state, double t,
                        double dt, const core::Vector3& p_W, const core::Vector3& v_W,
                        const core::Vector3& seen_p_W, const core::Vector3& seen_v_W,
                        core::Vector3& target_W);

}  // namespace kitt::sim
