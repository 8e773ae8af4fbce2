# PI-BB (Stulp & Sigaud), the paper's black-box optimiser, instantiated from _target_ with
# its own options only (the training's length is the budget group). The schema is made from
# mcexp.core.optim.PIBB's signature (mcexp.experiment.config): every option of the class can
# be set (optimizer.adaptation_rate=..., optimizer.sigma_floor=... in the weights' own units)
# and its defaults are the class's. sigma, the config's own: how far (m) one standard
# deviation of any DMP weight moves the controls at most (each weight scaled by its basis).
# Here only what differs from the class:
defaults:
  - /schema/optimizer_pibb@_here_
  - _self_

elitist: true  # the best policy evaluated so far joins every update's weighted average
