# @package _global_
# Friction-cone study (Section V-A, V-B): chamfer 30 mm; train DMP_0.6 and DMP_0.05
# (task.mu = the friction the policy is optimised for) and cross-test each in both worlds
# (eval.mu). python -m mcexp +experiment=friction -m
# The policies are trained robustly (S sampled hole poses): at the estimate alone the
# straight insertion is already the optimum and a base training leaves the squeeze where the
# start put it, so a base DMP_0.6 and DMP_0.05 would be the same policy and the study would
# not test friction. Each pair of jobs with one task.mu trains the same policy (the training
# does not depend on eval.mu) and tests it in its own world.
defaults:
  - /task: pih
  - override /method: robust

task:
  chamfer_ratio: 0.385

study: friction

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.385
      method: robust
      task.mu: 0.6,0.05
      eval.mu: 0.6,0.05
      seed: 0
