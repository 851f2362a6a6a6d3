# The paper's elbow refinement (Saveriano et al. 2015, Sec. V, Fig. 4-5), as a simulated human for
# kitt-sim: an unforeseen obstacle (a vertical pole) stands next to the elbow's path. When the
# elbow comes within 0.12 m of it, the user pushes the elbow away until it is 0.15 m clear, pushing
# harder (3 N up to 20 N) while the robot does not yield. The end-effector task is left alone.
#
#   kitt-sim --scenario scenarios/sim_elbow_obstacle.yaml
obstacles:
  - name: pole
    capsule: {p0: [-0.30, -0.22, 0.20], p1: [-0.30, -0.22, 0.90], radius: 0.04}
  - name: ball
    sphere: {center: [-0.45, 0.25, 0.10], radius: 0.05}
interactions:
  - name: elbow_away
    link: link_4
    point: [0.0, 0.0, 0.0]          # the A4 axis point (elbow), link_4 frame
    start: {near: {obstacle: pole, distance: 0.12}}
    push_away: {obstacle: pole, clearance: 0.15}
    stiffness: 500
    damping: 20
    force: {initial: 3, max: 20, rate: 10}
    end: {tolerance: 0.005, duration: 5.0}
