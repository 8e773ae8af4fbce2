# @package _global_
# robust_dr at the default budget trains as robust does (robust_pibb_fixed.yaml, with its
# reasons): R = 7 samples per update for 48 updates, 7,680 training rollouts, so that the two
# differ in the randomised physics alone.
optimizer:
  popsize: 7
budget:
  updates: 48
  patience: 48
