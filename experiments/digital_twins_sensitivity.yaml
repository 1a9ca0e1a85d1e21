# @package _global_
# Sensitivity of the digital-twins answer to the pilot-response rule (how a simulated pilot executes
# suggestions): 6 twins × (solo, the 5 RL/imitation assistants, 3 DL assistants) × 11 rules,
# 10 × 30-s trials per cell, crash predictor on, in an MLflow experiment of its own.
#   python -m vip.run -m experiment=digital_twins_sensitivity        (make sensitivity)
#   python -m vip.report        (figure + findings per rule in <out_dir>/sensitivity/; conf/report.yaml sensitivity_experiment)
# Rules (conf/response/): τ = 0 (immediate); lagged and onset at τ = 0.1, 0.2, 0.4 s of pendulum
# time; REF's queue rule at 60 and 20 frames/s; acceptance 0.5 and 1.0 at the default rule
# (acceptance 0.8 at the default rule is the main grid). One factor at a time, not a full
# factorial: 11 rules instead of 3 × 13, so each rule is compared with the same solo baseline.
# The DL assistants are the two of the paper's Table 3 (MLP-GMB-0, LSTM-G-0.2) and GRU-G-0.2, the
# third DL row of the paper's draft of that table; override `assistants=[...]` for others.
defaults:
  - override /crash_predictor: gru

experiment_name: digital_twins_sensitivity
trial:
  n_trials: 10
  duration_s: 30.0
  seed: 0
tracking:
  experiment: digital_twins_sensitivity
  log_plots: false
  log_trials: false            # the sensitivity report needs per-trial metrics only
assistants: [none, sac, ddpg, sac_bc, ddpg_bc, sac_airl, mlp_gmb_0, lstm_g_0.2, gru_g_0.2]
responses: [immediate, lagged_0.1, lagged_0.2, lagged_0.4, onset_0.1, onset_0.2, onset_0.4, ref_60, ref_20,
            accept_0.5, accept_1.0]

# Two cell groups (one job per worker), each 3 twins × 9 assistants × 11 rules = 297 cells: every
# network is evaluated once per update for the rows of all the rules it flies under, and rows
# whose windows are still identical across rules (trials of a pilot before a suggestion is
# executed; solo trials throughout) are evaluated once. To run some rules only:
#   python -m vip.run -m experiment=digital_twins_sensitivity 'responses=[lagged_0.4,ref_20]'
hydra:
  sweeper:
    params:
      pilots: '[good_vip,med_vip,bad_vip],[good_mars,med_mars,bad_mars]'
