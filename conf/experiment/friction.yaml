# @package _global_
# Friction-cone study (Section V-A, V-B): chamfer 30 mm; train DMP_0.6 and DMP_0.05
# (task.mu = the friction the policy is optimised for) and cross-test each in both worlds
# (eval.mu). python -m mcexp +experiment=friction -m
# The policies are trained robustly (S sampled hole poses): at the estimate alone the
# straight insertion is already the optimum and a base training leaves the squeeze where the
# start put it, so a base DMP_0.6 and DMP_0.05 would be the same policy and the study would
# not test friction. Each pair of jobs with one task.mu trains the same policy (the training
# does not depend on eval.mu) and tests it in its own world.
# Seeds 0, 1 and 2: Table I's design, three training seeds × 20 held-out trials each. The
# study had seed 0 alone (its cross-test at mu = 0.05: 16 against 20 of 20, b:c 4:0, p = 0.125,
# too few pairs to decide); the design below was fixed before seeds 1 and 2 ran. Both tests pair
# trials on (seed, trial) and pool the seeds: the squeeze by the one-sided Wilcoxon signed-rank
# test, the cross-test by the exact McNemar test (it holds where DMP_0.6 succeeds less often at
# mu = 0.05 and p < 0.05). Seeds 1 and 2 alone, which did not take part in the decision to add
# them, are reported beside the pooled test. No other design is tried.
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
      seed: 0,1,2
