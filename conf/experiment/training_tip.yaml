# @package _global_
# The training options under the tips' terminal cost (cost=tip, the default): PI-BB with 5 or
# 10 mm of control motion per weight's sigma, with and without covariance adaptation, robust
# (S = 20), 25 updates (8,000 training rollouts) and no early stop, seeds 0, 1, 2; CMA-ES as
# experiment/training_cmaes with the same overrides. Judged on the trials of eval.seed=7,
# never Table I's (eval.seed=2024). Give the task and its rows:
#   python -m mcexp +task=pih +experiment=training_tip -m task.chamfer_ratio=0.385,0.128
#   python -m mcexp +task=mmpih +experiment=training_tip -m task.chamfer_ratio=0.128
defaults:
  - override /method: robust

study: training_tip

eval:
  seed: 7

optimizer:
  popsize: 15  # R, pinned: 25 x 16 x 20 = 8,000 rollouts, as when it ran

budget:
  updates: 25
  patience: 25

hydra:
  sweeper:
    params:
      method: robust
      seed: 0,1,2
      optimizer.sigma: 0.005,0.01
      optimizer.adapt_covariance: false,true
