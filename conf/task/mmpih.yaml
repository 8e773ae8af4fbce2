# @package _global_
# Dual-arm multiple peg-in-hole: one object with two pegs 120 mm apart (Table I, multiple
# peg-in-hole rows). Only what differs from pih's defaults is set here.
task:
  name: mmpih
  n_pegs: 2
  chamfer_ratio: 0.192

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.192,0.128
      method: base,robust
      seed: 0,1,2
