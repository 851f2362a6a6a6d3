obstacles:
  - name: pole
    capsule: {p0: [-0.3, -0.22, 0.2], p1: [-0.3, -0.22, 0.9], radius: 0.04}
  - name: ball
    sphere: {center: [-0.45, 0.25, 0.1], radius: 0.05}
interactions:
  - name: first
    link: link_7
    point: [0, 0, 0.01]
    start: {time: 0.1}
    pull: {path: [{t: 0, p: [-0.5, 0.1, 0.4]}, {t: 0.5, p: [-0.45, 0.1, 0.45]}]}
    stiffness: 500
    damping: 20
    force: {initial: 3, max: 30, rate: 10}
    progress: {window: 0.2, min: 0.002}
    end: {tolerance: 0.01, duration: 2}
  - name: second
    after: first
    link: link_4
    start: {near: {obstacle: pole, distance: 0.12}}
    push_away: {obstacle: pole, clearance: 0.15}
  - name: third
    link: link_7
    start: {moving_for: 0.2, speed: 0.01, from: {point: [-0.5, 0.1, 0.4], within: 0.05}}
    pull: {target: [-0.5, 0.006, 0.027]}
