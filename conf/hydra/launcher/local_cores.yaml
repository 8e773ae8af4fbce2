# Local parallel jobs through joblib (the default launcher). mcexp gives each job
# cores / (jobs running side by side) MuJoCo threads, so jobs x threads = cores.
defaults:
  - joblib
n_jobs: -1
backend: loky
prefer: processes
