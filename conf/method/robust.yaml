# Robust DMP: trained over S hole poses sampled from N(z_est, Σ) (Eq. eq:cost). Its name and
# S are the schema's defaults (mcexp.experiment.config.MethodConfig); start, where its
# training starts, is RobustMethodConfig's: straight (Θ = 0, the straight insertion) or
# spiral (the spiral search's set points for the camera's error, projected onto the DMP:
# mcexp.experiment.job.start_weights), the default: it inserted 279 of 300 validation poses
# against the straight start's 252 over the 15 Table I robust jobs (the start stage's rule,
# one-sided Wilcoxon p = 0.0078; the book's "Terminal cost" chapter, "The start policy").
defaults:
  - /schema/method_robust@_here_
  - _self_
