# Hydra's joblib launcher with 2 workers (this machine's cores); override with hydra.launcher.n_jobs=N.
defaults:
  - joblib
  - _self_
n_jobs: 2
