# Robot configuration of the KUKA LWR 4+ for kitt processes (sim, controller, driver).
urdf: lwr4plus.urdf        # relative to this file
base_link: link_0          # robot base frame = world frame of every kitt message
tip_link: link_7           # flange
# Home configuration, rad (A1..A7): the flange about 0.2 m above the work table at
# x = -0.55 m, pointing down; the elbow (A4) about 0.55 m above the base.
home: [0.0, 0.85, 0.0, -1.6, 0.0, 0.7, 0.0]
