# @package _global_
# The training study: what makes robust training reliable on the rows where it stalled.
# Exploration 0.3 mm (about what the earlier 1 mm per weight moved the controls) or 5 mm of
# control motion per weight's sigma, with and without the elitist update, on the largest and
# the smallest pih chamfer, robust (S = 20), one seed. CMA-ES at 5 mm: experiment/training_cmaes.
defaults:
  - /task: pih
  - override /method: robust

study: training

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.385,0.128
      method: robust
      seed: 0
      optimizer.sigma: 0.0003,0.005
      optimizer.elitist: false,true
