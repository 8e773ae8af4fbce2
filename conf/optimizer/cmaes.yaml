# CMA-ES through pycma; sigma as for PI-BB (m of control per weight's sigma0);
# options: extra cma.CMAOptions.
name: cmaes
rollouts: 15
updates: 60
sigma: 0.005
tol: 1.0e-3
patience: 10
options: {}
