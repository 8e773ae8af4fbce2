# @package _global_
# Friction-cone study (Section V-A, V-B): chamfer 30 mm; train DMP_0.6 and DMP_0.05
# (task.mu = the friction the policy is optimised for) and cross-test each in both worlds
# (eval.mu). python -m mcexp +experiment=friction -m
defaults:
  - /task: pih
  - override /method: base

task:
  chamfer_ratio: 0.385

study: friction

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.385
      method: base
      task.mu: 0.6,0.05
      eval.mu: 0.6,0.05
      seed: 0
