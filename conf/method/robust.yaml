# Robust DMP: trained over S hole poses sampled from N(z_est, Σ) (Eq. eq:cost).
name: robust
scenarios: 20
