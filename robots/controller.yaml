# kitt-controller configuration (SI units). Every key is optional; unknown keys are an error.
# Live changes: TEACH_COMMAND SET_PARAMS with the same names (see controller/README.md).

# Table I thresholds on |f_e|, N (paper: fi = 5, fs = 15), and the hysteresis band below each.
fi: 5.0
fs: 15.0
hysteresis: 1.0
# Interaction task x_dot_ic = c f_e, m/(N s) (paper Sec. V-A).
c: 0.005
# Interaction dead band (all modes): x_dot_ic = c f (|f| - d) / |f| above d, zero below, N.
ic_deadband: 2.0
# First-order lag on x_dot_ic (an admittance with virtual mass ic_time_constant / c), s.
ic_time_constant: 0.05
# Task gains, 1/s: end-effector position, orientation, null-space point, joint hold.
k_ee: 20.0
k_ori: 20.0
k_ns: 10.0
k_hold: 10.0
# Damped least squares: singular values below ik_eps are damped (m for positions).
ik_eps: 0.02
# TTC weight dynamics: order s (w is C^s) and repeated real pole p, 1/s.
ttc_order: 2
ttc_pole: 10.0
# Force estimation: per-joint thresholds on |tau_ext|, Nm (A1..A7); DLS floor, m; residual
# margin to prefer a more distal contact link, Nm.
contact_thresholds: [1.0, 1.0, 0.6, 0.6, 0.4, 0.25, 0.25]
force_eps: 0.02
residual_margin: 0.05
# Tare (controller/README.md): at TEACH and EXECUTE the arm is held still for tare_time (s,
# 0 = off) with every joint slower than tare_rest_speed (rad/s); the window's mean tau_ext is
# the bias subtracted from then on, and each contact threshold above becomes at least
# tare_sigmas x the window's standard deviation. A sample with any |tau_ext| above
# tare_max_bias (Nm: KUKA's estimate is reported off by about 1.5 Nm) is a hand on the arm and
# restarts the window, as motion does. Without a full window in tare_max_wait (s) the command
# goes on with the previous tare.
tare_time: 0.2
tare_sigmas: 6.0
tare_rest_speed: 0.02
tare_max_wait: 2.0
tare_max_bias: 2.0
# Command limits: fraction of the URDF velocity limits; acceleration, rad/s^2; margin to the
# position limits, rad; longest integration step, s.
velocity_scale: 0.5
max_acceleration: 20.0
position_margin: 0.02
max_dt: 0.005
# Steps whose compute time exceeds this are overruns, s.
step_budget: 0.0002
# Publish TTC_STATUS every this many steps.
status_decimation: 1
# Driver holds: the driver's set-point (LWR_STATUS joint_position_commanded) farther than this
# from the previous command (rad, any joint) for this long (s) stops what runs (mode HELD) and
# restarts the command from the measured position; 0 turns it off.
setpoint_tolerance: 0.02
setpoint_hold_time: 0.05
# Approach to a primitive's start (m/s, s) and homing (rad/s, s).
approach_speed: 0.05
approach_min_time: 1.0
home_speed: 0.3
home_min_time: 1.0
home: [0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0]
# Grasp and release positions taught by touch (paper Sec. V-A): 1 on, 0 off; a touch ends after
# this long below fi - hysteresis, s.
touch_targets: 0
touch_release_time: 0.3
# A link counts as corrected in an execution (and gets a refinement demonstration) only after
# this long in total as the contact link of the interaction, s.
min_correction_time: 0.5
# After an end-effector shift that teaches nothing (no end-effector body was the contact for
# min_correction_time), the reference returns to the primitive once no contact was seen for
# offset_release_time (s), at approach_speed; ee_offset_return 0 keeps the shift instead.
ee_offset_return: 1
offset_release_time: 0.5
# Demonstrations: recording period and longest recording, s.
record_period: 0.01
max_record_time: 120.0
# Cartesian impedance comparison mode (paper Fig. 6): S = 200 I N/m, D = 2 * 0.7 * sqrt(200) I;
# rotational stiffness Nm/rad and damping Nm s/rad, joint damping Nm s/rad (small: they act on
# the light wrist joints, where an explicit damping d is stable at 1 kHz only for d dt / I < 1).
impedance_stiffness: 200.0
impedance_damping_ratio: 0.7
impedance_rot_stiffness: 20.0
impedance_rot_damping: 0.05
impedance_joint_damping: 0.05
# Joint impedance output for kitt-fri --strategy 30 (controller/README.md, "Joint impedance"):
# 1 publishes LWR_IMPEDANCE_COMMAND every step. Hand guiding (TEACH, WAIT_GRASP, WAIT_RELEASE)
# at teach_stiffness Nm/rad (0: gravity compensation) and teach_damping (normalised), the set-point
# on the measured arm; every other mode at execute_stiffness and execute_damping. 0 (default):
# joint positions only, and teach mode is the admittance above.
joint_impedance: 0
teach_stiffness: 0.0
teach_damping: 0.3
execute_stiffness: 1000.0
execute_damping: 0.7
