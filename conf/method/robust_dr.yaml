# Robust DMP with domain randomisation of the model: each of the S scenarios draws a hole pose
# (as robust does, the same poses for one seed) and its own physics from the world's ranges
# (world=proxy). Not in the paper. S and start: the schema's defaults, as robust's
# (mcexp.experiment.config.RobustMethodConfig).
defaults:
  - /schema/method_robust@_here_
  - _self_

name: robust_dr
