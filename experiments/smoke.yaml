# @package _global_
# A small sweep with the analytic baselines: a delayed PD pilot, solo and with a PD assistant.
#   python -m vip.run -m experiment=smoke        (in the MLflow experiment `smoke`)
experiment_name: smoke
tracking:
  experiment: smoke
trial:
  n_trials: 3
hydra:
  sweeper:
    params:
      assistant: none,pd
      trial.seed: 0,1,2
