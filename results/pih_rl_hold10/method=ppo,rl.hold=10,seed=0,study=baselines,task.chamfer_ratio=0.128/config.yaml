task:
  name: pih
  n_pegs: 1
  peg_width: 0.078
  peg_length: 0.5
  peg_spacing: 0.12
  thickness: 0.04
  grasp_width: null
  grasp_height: 0.05
  mass: 0.15
  pad_thickness: 0.008
  pad_height: 0.03
  pad_mass: 0.05
  mu: 0.6
  mu_hole: 0.5
  chamfer_ratio: 0.128
  clearance: 0.001
  insertion_depth: 0.02
  wall_width: 0.06
  squeeze: 0.025
  start_gap: 0.02
  with_hole: true
physics:
  kc: 1000.0
  damping: 20.0
  gravity: 9.81
  timestep: 0.0025
  contact_timeconst: 0.004
  settle_time: 0.5
  threads: null
method:
  name: ppo
  scenarios: 20
optimizer:
  _target_: mcexp.core.optim.PIBB
  popsize: 15
  sigma: 0.01
  eliteness: 10.0
  covariance_decay: 0.95
  adapt_covariance: false
  adaptation_rate: 0.1
  sigma_floor: 0.0
  elitist: true
  reuse: 0
budget:
  updates: 24
  tol: 0.01
  patience: 24
  shrunk: 1.0
policy:
  n_basis: 8
  duration: 2.0
  dt: 0.01
  alpha: 25.0
  width: 0.75
cost:
  alpha:
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 0.001
  d0: 0.001
  l0: 0.025
  k_t: 10000.0
  k_r: 10.0
  terminal_length: 0.039
  terminal: tip
  saturate: true
uncertainty:
  name: camera
  sigma_xy: 0.00034
  sigma_theta_deg: 3.63
  frame: target
  pivot_depth: 0.05
eval:
  trials: 20
  seed: 2024
  depth_fraction: 0.5
  angle_tol_deg: 5.0
  unstable_angle_deg: 30.0
  hold_tol: 0.02
  mu: null
  video: false
world:
  name: sim
  pad_mu: 0.0
  hole_mu: 0.0
  kc: 0.0
  damping: 0.0
  mass: 0.0
  grasp_offset: 0.0
  latency: 0.0
  setpoint_noise: 0.0
  camera_bias_xy: 0.0
  camera_bias_theta_deg: 0.0
rl:
  budget: 1.0
  episodes: 7680
  n_envs: 8
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -2.3
  hidden: 64
  max_step: 0.064
  residual: true
  hold: 10
  curve_points: 10
seed: 0
study: baselines
