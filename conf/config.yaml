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
# How the cells' networks (DL pilots and assistants, SB3 actors, the crash GRU) are evaluated:
# torch (eager fp32, the reference), onnx (ONNX Runtime, fp32, CPU, one thread; each network
# exported in memory when its cell group is built) or auto (per architecture, the runtime `auto`
# names: torch, onnx or onnx_unrolled, ONNX Runtime on the network with its recurrent layers
# written out as time steps, vip.models.unrolled; an architecture it does not list: torch). auto is
# the default: every network it puts on ONNX Runtime stays within 1e-6 of eager per call
# (tests/test_onnx_runtime.py), and it makes the grid faster (README, Benchmarks). A runtime other than torch is part of the
# cells' resume and baseline keys (vip.cells.semantic_config); torch cells keep the keys they had.
inference:
  runtime: auto
  # benchmarks/inference.py, idle 2-core machine, 1 thread: ONNX Runtime is faster than eager for
  # every architecture at 1, 30 and 330 rows (0.19–0.88 of eager's time) except the plain RNN at
  # 30 and 330 rows (1.24×, 1.86× eager's), whose unrolled form takes 0.34–0.53 of eager's time
  # (fused ONNX ops are the faster form of the LSTMs and GRUs), all within 1e-6 of eager
  auto: {mlp: onnx, rnn: onnx_unrolled, lstm: onnx, gru: onnx, crash_gru: onnx, sac_actor: onnx, td3_actor: onnx}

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
