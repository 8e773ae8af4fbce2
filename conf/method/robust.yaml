# Robust DMP: trained over S hole poses sampled from N(z_est, Σ) (Eq. eq:cost). Its name and
# S are the schema's defaults (mcexp.experiment.config.MethodConfig).
