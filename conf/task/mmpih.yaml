# @package _global_
# Dual-arm multiple peg-in-hole: one object with n_pegs pegs (Table I, multiple peg-in-hole).
task:
  name: mmpih
  n_pegs: 2
  peg_spacing: 0.12
  peg_width: 0.078
  peg_length: 0.05
  grasp_height: 0.05
  mass: 0.15
  mu: 0.6
  mu_hole: 0.5
  chamfer_ratio: 0.192
  clearance: 0.001
  insertion_depth: 0.02
  squeeze: 0.025
  start_gap: 0.02

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.192,0.128
      method: base,robust
      seed: 0,1,2
