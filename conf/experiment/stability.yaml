# @package _global_
# Stability study (Section V-C): the thin handle; DMP_unst without the stability cost
# (alpha4 = 0) and DMP_st with it. python -m mcexp +experiment=stability -m
defaults:
  - /task: thin
  - override /method: base

study: stability

hydra:
  sweeper:
    params:
      method: base
      cost.alpha: "[1.0,1.0,1.0,0.0,0.001],[1.0,1.0,1.0,1.0,0.001]"
