# One cell of the co-performance study: pilot × assistant × crash predictor × trial parameters.
#   python -m vip.run pilot=pd assistant=pd
#   python -m vip.run -m pilot=pd assistant=none,pd trial.seed=0,1,2
defaults:
  - physics: pyvip
  - trial: default
  - pilot: pd
  - assistant: none
  - crash_predictor: none
  - tracking: local
  - _self_
  - experiment: null           # experiments/*.yaml (`experiment=digital_twins`)
  - override hydra/launcher: joblib2   # joblib, 2 workers; hydra/launcher=local|slurm for submitit

# Rerun a cell even if the store already holds a FINISHED run with the same resume key.
force: false

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    mlflow:
      _target_: vip.tracking.SweepTracking
