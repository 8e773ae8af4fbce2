# PI-BB (Stulp & Sigaud), the paper's black-box optimiser. sigma: how far (m) one standard
# deviation of any DMP weight moves the controls at most (each weight scaled by its basis);
# elitist: the best policy evaluated so far joins every update's weighted average.
name: pibb
rollouts: 15
updates: 60
sigma: 0.005
tol: 1.0e-3
patience: 10
eliteness: 10.0
covariance_decay: 0.95
adapt_covariance: false
elitist: true
