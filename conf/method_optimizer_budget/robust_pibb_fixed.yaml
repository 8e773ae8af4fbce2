# @package _global_
# The robust methods' training at the default budget (method=robust or robust_dr with
# optimizer=pibb and budget=fixed; conf/config.yaml picks this file by those three choices):
# R = 7 samples per update for 48 updates, so that a job still simulates
# 48 x (R + 1) x S = 48 x 8 x 20 = 7,680 training rollouts, the default budget's.
# Chosen by the samples stage's rule (dvc.yaml), set before that study's first run and judged
# on each seed's validation poses only (trials of eval.seed=7, never Table I's): over the 15
# Table I robust jobs it inserted 292 of 300 after its last update against 279 for R = 15 in
# 24 updates (7 better, 0 worse, 8 level; one-sided Wilcoxon p = 0.008).
# Its scope is the study's: robust training over S sampled poses. base (S = 1) keeps
# R = 15 in 24 updates, so that its counts stay the calibration's check; robust_dr takes the
# robust shape so that it differs from robust in the randomised physics alone.
# Any value given on the command line (optimizer.popsize=15 budget.updates=24
# budget.patience=24: the earlier shape) or by an experiment wins over this file.
optimizer:
  popsize: 7
budget:
  updates: 48
  patience: 48
