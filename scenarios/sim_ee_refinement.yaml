# The paper's end-effector refinement (Saveriano et al. 2015, Sec. V, Fig. 3), as a simulated
# human for kitt-sim: about 3 s into an execution the user grabs the flange and pulls it toward the
# new target p_bar = [-0.5, 0.006, 0.027] m (the learned target was [-0.6, 0.14, 0.027] m). A robot
# that does not follow makes the user pull harder: the force limit grows from 3 N at 8 N/s up to
# 25 N, crossing the controller's fi = 5 N and fs = 15 N thresholds on the way.
#
#   kitt-sim --scenario scenarios/sim_ee_refinement.yaml
interactions:
  - name: move_target
    link: link_7
    point: [0.0, 0.0, 0.0]          # flange origin, link_7 frame
    start: {moving_for: 3.0, speed: 0.01}
    pull: {target: [-0.5, 0.006, 0.027]}
    stiffness: 400                  # N/m
    damping: 20                     # N s/m
    force: {initial: 3, max: 25, rate: 8}
    progress: {window: 0.2, min: 0.002}
    end: {tolerance: 0.01, duration: 6.0}
