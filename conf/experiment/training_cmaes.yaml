# @package _global_
# The training study's CMA-ES arm (see experiment/training.yaml): 5 mm of exploration (the
# optimizer's default sigma), the same rows and seed. python -m mcexp +experiment=training_cmaes -m
defaults:
  - /task: pih
  - override /method: robust
  - override /optimizer: cmaes

study: training

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.385,0.128
      method: robust
      seed: 0
