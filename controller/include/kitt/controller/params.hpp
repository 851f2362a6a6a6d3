#pragma once
/// @file
/// Parameters of kitt-controller: defaults, validation and live changes by name (TEACH_COMMAND
/// SET_PARAMS); loading from YAML is params_file.hpp (kitt_controller_node). Units SI; names
/// as used in SET_PARAMS.

#include <string>

#include "kitt/controller/force_estimation.hpp"
#include "kitt/controller/ttc.hpp"
#include "kitt/core/types.hpp"

namespace kitt::controller {

struct ControllerParams {
  // Table I thresholds on |f_e|, N, and the hysteresis band below each threshold, N.
  double fi = 5.0;
  double fs = 15.0;
  double hysteresis = 1.0;
  // Interaction task x_dot_ic = c f_e (Eq. 6), m/(N s).
  double c = 0.005;
  // Interaction task dead band: x_dot_ic = c f (|f| - d) / |f| above d, 0 below (all modes), N.
  // Suppresses noise and makes x_dot_ic continuous when the contact detection switches off.
  double ic_deadband = 2.0;
  // Time constant of the first-order lag on x_dot_ic (virtual mass tau / c), s; 0 = none.
  double ic_time_constant = 0.05;
  // Closed-loop gains of the tasks, 1/s: end-effector position, orientation, null-space point.
  double k_ee = 20.0;
  double k_ori = 20.0;
  double k_ns = 10.0;
  // Joint-space hold task gain, 1/s.
  double k_hold = 10.0;
  // IK: singular-value floor of the damped inverse (see prioritized_ik.hpp).
  double ik_eps = 0.02;
  // TTC weight dynamics: order s and repeated pole p, 1/s.
  TtcParams ttc;
  // Force estimation (thresholds per joint, Nm; see force_estimation.hpp).
  ForceEstimationParams force;
  // Joint velocity limit as a fraction of the URDF limits; joint acceleration limit of the
  // command, rad/s^2; margin kept from the position limits, rad.
  double velocity_scale = 0.5;
  // The robot configuration's limits.velocity_scale (kitt/config/robot_config.hpp): the largest
  // velocity_scale this cell allows, also for SET_PARAMS. Set from the robot file, not here.
  double max_velocity_scale = 1.0;
  double max_acceleration = 20.0;
  double position_margin = 0.02;
  // Largest dt used for one step (a longer gap between statuses is integrated as this), s.
  double max_dt = 0.005;
  // Steps whose compute time exceeds this are counted as overruns, s.
  double step_budget = 2e-4;
  // Publish TTC_STATUS every this many steps.
  int status_decimation = 1;
  // Approach to the start of a primitive: speed, m/s, and shortest duration, s.
  double approach_speed = 0.05;
  double approach_min_time = 1.0;
  // HOME: joint speed, rad/s, and shortest duration, s.
  double home_speed = 0.3;
  double home_min_time = 1.0;
  core::JointVector home;
  // Grasp and release positions taught by touch (paper Sec. V-A): on (1) or off (0); the touch
  // ends when |f_e| stayed below fi - hysteresis for this long, s.
  bool touch_targets = false;
  double touch_release_time = 0.3;
  // A link counts as corrected in an execution (and gets a refinement demonstration) only if
  // the interaction had it as the contact link for at least this long in total, s. A push on
  // the flange along the tool axis loads no wrist joint and is momentarily attributed to
  // link_4 (force_estimation.hpp); without this, such a blip would teach an elbow primitive.
  double min_correction_time = 0.5;
  // Tare (controller/README.md, "Tare"): at TEACH and EXECUTE the arm is held for tare_time (s) at
  // rest (every measured joint speed below tare_rest_speed, rad/s; the window restarts when it
  // moves) and the mean external torque of the window becomes the bias subtracted from
  // tau_ext; each joint's contact threshold becomes max(contact_threshold_j, tare_sigmas x the
  // window's standard deviation). A sample with any |tau_ext_j| above tare_max_bias (Nm) is a
  // hand on the robot, not a bias: it restarts the window too. After tare_max_wait (s) without
  // a full window the command goes on with the previous tare (counted). tare_time 0 turns the
  // tare off.
  double tare_time = 0.2;
  double tare_sigmas = 6.0;
  double tare_rest_speed = 0.02;
  double tare_max_wait = 2.0;
  double tare_max_bias = 2.0;
  // After an interaction that moved the end-effector reference (ee_offset) but teaches nothing
  // on the end effector (no end-effector body was the contact for min_correction_time: no
  // refinement of "ee" comes of it), the reference returns to the primitive once no contact was
  // seen for offset_release_time (s): a quintic blend of the offset to zero at approach_speed
  // (at least approach_min_time). A new contact stops the return. ee_offset_return 0 keeps the
  // shift to the end of the execution (the behaviour before issue 18).
  bool ee_offset_return = true;
  double offset_release_time = 0.5;
  // Recording period of demonstrations, s, and longest recording, s.
  double record_period = 0.01;
  double max_record_time = 120.0;
  // Driver holds: when the driver's set-point (LWR_STATUS joint_position_commanded) is farther
  // than setpoint_tolerance (rad, any joint) from the controller's previous command for
  // setpoint_hold_time (s), what runs is stopped (mode HELD) and the command restarts from the
  // measured position. One cycle of lag at the velocity limit is ~2e-3 rad; kitt-fri engages
  // only within 0.05 rad. 0 turns the check off.
  double setpoint_tolerance = 0.02;
  double setpoint_hold_time = 0.05;
  // Cartesian impedance comparison mode: stiffness N/m, damping ratio (D = 2 ratio sqrt(S),
  // unit mass, paper Fig. 6), rotational stiffness Nm/rad and damping Nm s/rad, joint damping
  // Nm s/rad. The rotational and joint damping act on the wrist joints directly, whose link
  // inertia is tiny (7e-5 kg m^2 about a7 in the LWR model without rotor inertia): an explicit
  // damping d is stable at 1 kHz only for d dt / I < 1, hence the small defaults.
  double impedance_stiffness = 200.0;
  double impedance_damping_ratio = 0.7;
  double impedance_rot_stiffness = 20.0;
  double impedance_rot_damping = 0.05;
  double impedance_joint_damping = 0.05;
  // Joint impedance output, for kitt-fri in KRL strategy 30 (drivers/fri/README.md). Off: joint
  // positions only, and teach mode is the position-mode admittance above (the fallback). On:
  // every step also gives a stiffness (Nm/rad) and a normalised damping for LWR_IMPEDANCE_COMMAND:
  // hand guiding (TEACH, WAIT_GRASP, WAIT_RELEASE, not during a tare) at teach_stiffness
  // (0: gravity compensation) and teach_damping with the set-point on the measured arm, so the
  // arm moves freely under the hand and the recording is the hand's motion; IMPEDANCE (Fig. 6)
  // at zero stiffness with its torques as the added torque; every other mode at
  // execute_stiffness and execute_damping under the kinematic control. Read from the file only.
  bool joint_impedance = false;
  double teach_stiffness = 0.0;
  double teach_damping = 0.3;
  double execute_stiffness = 1000.0;
  double execute_damping = 0.7;
};

/// Defaults for a robot with @p num_joints joints (thresholds from defaultTorqueThresholds,
/// home = 0).
ControllerParams defaultParams(int num_joints);

/// Validate every field. @throws core::ConfigError naming field, value and limit.
void validate(const ControllerParams& params, int num_joints);

/// "controller parameter '<field>' = <value>: expected <limit>", the text of a ConfigError.
std::string describeParam(const std::string& field, double value, const std::string& limit);

/// Outcome of a live change.
enum class SetParamResult { kOk, kUnknownName, kInvalidValue };

/// Set one parameter by its SET_PARAMS name on @p params (not validated across fields: call
/// validateLive afterwards). Names: fi, fs, hysteresis, c, ic_deadband, ic_time_constant, k_ee, k_ori, k_ns,
/// k_hold, ik_eps, ttc_pole, force_eps, tare_time, tare_sigmas, residual_margin, contact_threshold (all joints),
/// contact_threshold_<j> (joint j, 0-based), velocity_scale, max_acceleration,
/// status_decimation, touch_targets, touch_release_time, ee_offset_return, offset_release_time, approach_speed, setpoint_tolerance,
/// setpoint_hold_time, impedance_stiffness,
/// impedance_damping_ratio, impedance_rot_stiffness. The TTC order cannot change live.
/// RT-safe: no (string compares), but does not allocate.
SetParamResult setParam(ControllerParams& params, const std::string& name, double value);

/// True when @p params is valid (the live counterpart of validate(), no throw).
bool validLive(const ControllerParams& params, int num_joints);

/// The first problem of @p params as describeParam() words it, or "" when they are valid.
std::string liveProblem(const ControllerParams& params, int num_joints);

/// The limit a SET_PARAMS value of @p name failed in setParam() (kInvalidValue), in words.
std::string setParamLimit(const std::string& name);

}  // namespace kitt::controller
