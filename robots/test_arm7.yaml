# Robot configuration of test_arm7, the made-up 7-joint arm of kitt's tests (kitt-sim --config).
urdf: test_arm7.urdf       # relative to this file
base_link: base
tip_link: tool
# Start pose, rad (j1..j7): bent, away from the limits.
home: [0.2, 0.5, 0.1, -0.8, 0.3, 0.6, 0.0]
