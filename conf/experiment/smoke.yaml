# @package _global_
# A tiny end-to-end run: seconds, not minutes (tests, first contact with the tool).
optimizer:
  rollouts: 4
  updates: 2
method:
  scenarios: 2
policy:
  duration: 0.4
  n_basis: 3
eval:
  trials: 2
seed: 7
