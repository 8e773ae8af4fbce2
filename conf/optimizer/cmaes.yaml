# CMA-ES through pycma, instantiated from _target_; sigma as for PI-BB (m of control per
# weight's sigma0); options: further cma.CMAOptions, added one by one
# (+optimizer.options.CMA_elitist=true). The schema is made from mcexp.core.optim.CMAES's
# signature (mcexp.experiment.config): every value here is its default.
defaults:
  - /schema/optimizer_cmaes@_here_
  - _self_
