# 20 paired test trials with their own seed; success thresholds (mcexp.sim.success).
trials: 20
seed: 2024
depth_fraction: 0.5
angle_tol_deg: 5.0
unstable_angle_deg: 30.0
hold_tol: 0.02
video: false
mu: null  # the test world's pad friction (the friction study's cross-test); null: task.mu
