# @package _global_
# Stability study (Section V-C): the thin handle; DMP_unst without the stability cost
# (alpha4 = 0) and DMP_st with it. python -m mcexp +experiment=stability -m
defaults:
  - /task: thin
  - override /method: base
  - override /budget: full

study: stability

# Squeezing from the start's 10 mm toward l0 = 25 mm is a 15 mm change: train longer than
# Table I (at its 5 mm exploration, and with the full budget's patience: the fast budget
# stops on the plateaus this search crosses), so that a policy without the stability cost can
# find the crossing it is tempted by.
budget:
  updates: 100

hydra:
  sweeper:
    params:
      method: base
      cost.alpha: "[1.0,1.0,1.0,0.0,0.001],[1.0,1.0,1.0,1.0,0.001]"
