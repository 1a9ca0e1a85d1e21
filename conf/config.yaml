# One cell of the co-performance study: pilot × assistant × crash predictor × trial parameters.
#   python -m vip.run pilot=pd assistant=pd
#   python -m vip.run -m pilot=pd assistant=none,pd trial.seed=0,1,2
#   python -m vip.run -m pilot=pd,human_good 'assistants=[none,pd]'   # 2 cell groups of 2 cells
#   python -m vip.run 'pilots=[pd,human_good]' 'assistants=[none,pd]'  # 1 cell group of 4 cells
defaults:
  - physics: pyvip
  - trial: default
  - response: null             # conf/response/*.yaml: a pilot-response rule preset (sensitivity sweeps)
  - pilot: pd
  - assistant: none
  - crash_predictor: none
  - tracking: local
  - inference: default        # how the networks are evaluated (conf/inference/default.yaml)
  - _self_
  - experiment: null           # experiments/*.yaml (`experiment=digital_twins`)
  - override hydra/launcher: joblib2   # joblib, 2 workers; hydra/launcher=local|slurm for submitit
  - override hydra/sweeper: vip        # the basic sweeper's product + hydra.sweeper.split_last (hydra_plugins/vip_sweeper)
  - override hydra/help: run            # python -m vip.run --help (conf/hydra/help/run.yaml)

# Rerun a cell even if the store already holds a FINISHED run with the same resume key.
force: false
# Whose trained models the cells use: every trained model is named `models:/<name>@${profile}`, the
# version `python -m vip.train ... profile=<profile>` registered last (quick | paper).
profile: quick
# Cell groups. null, null, null: the job is one cell. Lists of options (assistants=[none,pd,sac],
# pilots=[pd,human_good], responses=[lagged_0.4,ref_60]): the job is every listed pilot (or
# `pilot`) × every listed assistant (or `assistant`) × every listed pilot-response rule (or
# `response`), simulated together — each pilot and assistant network evaluated once per update
# for all the cells it is in, whatever their rule, the crash predictor once for all — and logged
# as one run per cell, the same run (config, resume key) the cell gets as a job of its own.
pilots: null
assistants: null
responses: null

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
