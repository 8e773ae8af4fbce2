# How long a training runs: at most `updates`, or until the incumbent improved by less than
# `tol` (relative) over `patience` updates, having improved by at least 5 % on its start, with
# the exploration shrunk to `shrunk` of its start. The paper's runs: trainings are still
# improving when they end (python -m mcexp.experiment.convergence). budget=fast stops sooner.
updates: 60
tol: 1.0e-3
patience: 10
shrunk: 0.25
