# @package _global_
# A tiny end-to-end run: seconds, not minutes (tests, first contact with the tool).
optimizer:
  popsize: 4
budget:
  updates: 2
method:
  scenarios: 2
policy:
  duration: 0.4
  n_basis: 3
eval:
  trials: 2
seed: 7
