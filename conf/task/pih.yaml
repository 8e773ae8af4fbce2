# @package _global_
# Dual-arm single peg-in-hole (Table I, peg-in-hole rows).
task:
  name: pih
  n_pegs: 1
  peg_width: 0.078
  peg_length: 0.05
  grasp_height: 0.05
  mass: 0.15
  mu: 0.6
  mu_hole: 0.5
  chamfer_ratio: 0.385
  clearance: 0.001
  insertion_depth: 0.02
  squeeze: 0.025
  start_gap: 0.02

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.385,0.256,0.128
      method: base,robust
      seed: 0,1,2
