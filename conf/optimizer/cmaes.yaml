# CMA-ES through pycma; options: extra cma.CMAOptions.
name: cmaes
rollouts: 15
updates: 60
sigma: 0.001
tol: 1.0e-3
patience: 5
options: {}
