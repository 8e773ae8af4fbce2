# PI-BB (Stulp & Sigaud), the paper's black-box optimiser.
name: pibb
rollouts: 15
updates: 60
sigma: 0.001
tol: 1.0e-3
patience: 5
eliteness: 10.0
covariance_decay: 0.95
adapt_covariance: false
