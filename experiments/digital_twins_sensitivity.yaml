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
  log_trial_metrics: false     # ... from per_trial_metrics.csv (as in experiment=digital_twins)
pilots: [good_vip, med_vip, bad_vip, good_mars, med_mars, bad_mars]
assistants: [none, sac, ddpg, sac_bc, ddpg_bc, sac_airl, mlp_gmb_0, lstm_g_0.2, gru_g_0.2]

# One cell group (job) per rule, 6 twins × 9 assistants each. The cells of several rules can also
# run as one group (`responses=[...]` instead of this sweep: each network evaluated once per update
# for all the rules' rows). Measured on the quick store, 2 workers, as 2 groups of 3 twins × 9
# assistants × 11 rules: the sweep's runs span 6:41 instead of 7:49 and its networks take 20 % less
# CPU (pilots, assistants), but the command takes as long (9:36 with its 1:43 preflight, as the
# per-rule sweep from the grid's end in a fresh-clone reproduction), the MARS twins' group running
# 30 % longer than the VIP twins'; and torch networks' last-bit batch-size differences move the
# trials of 386 of the 594 cells (crash counts of 140), so the README's figures are this layout's.
# The last rule's cells run as 2 jobs, its assistants dealt to them in turn (hydra_plugins/vip_sweeper):
# 11 alike jobs on 2 workers left one worker idle for the whole last job; 12 jobs end together. The
# same cells, every metric bit for bit the same (each assistant sees the rows it saw; on the default
# runtimes the twins and the crash GRU give each row the same bits in any batch); the layout is this
# file's, so one worker or two give the same numbers.
hydra:
  sweeper:
    split_last: 2
    params:
      response: immediate,lagged_0.1,lagged_0.2,lagged_0.4,onset_0.1,onset_0.2,onset_0.4,ref_60,ref_20,accept_0.5,accept_1.0
