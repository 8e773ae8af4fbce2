# How long a training runs: at most `updates`, or until the incumbent improved by less than
# `tol` (relative) over `patience` updates, having improved by at least 5 % on its start.
updates: 60
tol: 1.0e-3
patience: 10
