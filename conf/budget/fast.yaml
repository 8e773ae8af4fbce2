# A faster budget for exploring (budget=fast): stop once the incumbent improved by less than
# 1 % over 5 updates, whatever the exploration, having improved by at least 5 % on its start.
# The convergence study: on the Table I rows it keeps every held-out success of the default
# budget with about a third of the rollouts, but returns costlier policies (README).
updates: 60
tol: 0.01
patience: 5
shrunk: 1.0
