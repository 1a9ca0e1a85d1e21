# Train one model and register it: python -m vip.train model=<kind>/<name> [profile=quick|paper]
#   kinds: dl/ (digital twins and DL assistants), rl/ (SAC, DDPG, BC, AIRL), crash/ (crash predictor)
defaults:
  - model: ???
  - data: default
  - physics: pyvip
  - tracking: local
  - _self_
  - experiment: null
  - override hydra/launcher: joblib2   # joblib, 2 workers; hydra/launcher=local|slurm for submitit
  - override hydra/sweeper: vip        # the basic sweeper, without composing every job again (hydra_plugins/vip_sweeper)
  - override hydra/help: train          # python -m vip.train --help (conf/hydra/help/train.yaml)

profile: quick                 # quick: minutes, for CI and trying things out; paper: the study's budgets
                               # (also the alias the new version gets: models:/<name>@quick)
seed: 0
force: false                   # retrain even if a FINISHED run with the same config exists
tracking:
  experiment: training         # the MLflow experiment of every training run (vip.select_pilots' too)

hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: outputs/train-multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    mlflow:
      _target_: vip.tracking.SweepTracking
