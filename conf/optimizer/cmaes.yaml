# CMA-ES through pycma, instantiated from _target_; sigma as for PI-BB (m of control per
# weight's sigma0); options: further cma.CMAOptions.
defaults:
  - /schema/optimizer_cmaes@_here_
  - _self_

_target_: mcexp.core.optim.CMAES
popsize: 15
sigma: 0.005
options: {}
