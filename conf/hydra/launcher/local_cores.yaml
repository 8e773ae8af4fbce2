# Local parallel jobs through joblib; each job gets cores / n_jobs MuJoCo threads.
defaults:
  - joblib
n_jobs: 2
backend: loky
prefer: processes
