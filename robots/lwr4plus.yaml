# Robot configuration of the KUKA LWR 4+ for kitt processes (sim, controller, driver).
urdf: lwr4plus.urdf        # relative to this file
base_link: link_0          # robot base frame = world frame of every kitt message
tip_link: link_7           # flange
# Home configuration, rad (A1..A7): the flange about 0.2 m above the work table at
# x = -0.55 m, pointing down; the elbow (A4) about 0.55 m above the base.
home: [0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0]
# A tool on the flange (none here): kitt-sim, kitt-controller, kitt-fri and kitt-console join it
# to the URDF chain at load time (its mass in the dynamics, the TCP the chain's tip), and
# `kitt-info --config` prints the KRC's $TOOL / $LOAD to set to match. A `krc:` block holds what
# is set on the KRC; loading fails, naming the field and the value to set, when it does not match
# the tool (docs/real-robot.md, step 1). Flange frame F = link_7; units kg, m, kg m^2, rad; KRC
# values in mm, deg, kg, kg m^2.
# tool:
#   name: gripper
#   mass: 0.8
#   com: [0.0, 0.0, 0.05]                      # m in F
#   inertia: [0.002, 0.002, 0.001, 0, 0, 0]    # ixx iyy izz ixy ixz iyz about the COM, F axes
#   tcp: {xyz: [0.0, 0.0, 0.12], rpy: [0, 0, 0]}
# krc:
#   tool: [0, 0, 120, 0, 0, 0]                 # $TOOL X Y Z (mm) A B C (deg)
#   load: {mass: 0.8, cm: [0, 0, 50, 0, 0, 0], j: [0.002, 0.002, 0.001]}   # $LOAD M, CM, J
# The cell's limits (none here): kitt-fri takes them unless its option is given; kitt-controller
# refuses a velocity_scale above limits.velocity_scale (also by SET_PARAMS).
# limits: {velocity_scale: 0.2, limit_margin_deg: 1, ext_torque_fraction: 0.4,
#          torque_fraction: 0.1, max_stiffness: 2000}
