# The longer budget (budget=full), the default before the convergence study: stop once the
# incumbent improved by less than 0.1 % over 10 updates with the exploration shrunk to a
# quarter of its start, having improved by at least 5 % on its start; at most `updates`
# (the schema's, mcexp.experiment.config.BudgetConfig: here only what differs from it).
# Its trainings are still improving when they end (mcexp convergence).
tol: 1.0e-3
patience: 10
shrunk: 0.25
