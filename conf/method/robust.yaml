# Robust DMP: trained over S hole poses sampled from N(z_est, Σ) (Eq. eq:cost). Its name and
# S are the schema's defaults (mcexp.experiment.config.MethodConfig); start, where its
# training starts, is RobustMethodConfig's: straight (Θ = 0, the straight insertion) or
# spiral (the spiral search's set points for the camera's error, projected onto the DMP:
# mcexp.experiment.job.start_weights).
defaults:
  - /schema/method_robust@_here_
  - _self_
