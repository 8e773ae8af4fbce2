# PI-BB (Stulp & Sigaud), the paper's black-box optimiser, instantiated from _target_ with
# its own options only (the training's length is the budget group). sigma: how far (m) one
# standard deviation of any DMP weight moves the controls at most (each weight scaled by its
# basis); elitist: the best policy evaluated so far joins every update's weighted average.
defaults:
  - /schema/optimizer_pibb@_here_
  - _self_

_target_: mcexp.core.optim.PIBB
popsize: 15
sigma: 0.005
eliteness: 10.0
covariance_decay: 0.95
adapt_covariance: false
elitist: true
reuse: 0  # K: the previous update's best samples that join the next one's (R - K new)
