# @package _global_
# Sensitivity study, trained cells over the camera's rotation error: sigma_theta at half and
# twice the paper's 3.63 deg, on the paper's target frame, pih at the smallest chamfer, base
# against robust. python -m mcexp +experiment=sensitivity_theta -m
#   hydra.sweep.dir=results/sensitivity/trained_theta
defaults:
  - /task: pih

task:
  chamfer_ratio: 0.128

study: sensitivity

uncertainty:
  frame: target

hydra:
  sweeper:
    params:
      task.chamfer_ratio: 0.128
      method: base,robust
      uncertainty.frame: target
      uncertainty.sigma_theta_deg: 1.815,7.26
      seed: 0
