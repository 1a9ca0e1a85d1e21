# @package _global_
# The digital-twins study (paper §5.1): 6 pilots × (21 assistants + the solo baseline) = 132 cells,
# 30 × 30-s trials per cell (trials 0–2 are the paper's 3-trial study: trials pair across cells by
# index), the GRU crash predictor gating suggestions, REF's pilot-response rule (trial.follow=ref,
# the default), 2 joblib workers, in the MLflow experiment `digital_twins`.
#   python -m vip.run -m experiment=digital_twins                      (make grid PROFILE=paper)
#   python -m vip.run -m experiment=digital_twins trial.n_trials=10    (make grid, quick)
#   python -m vip.run -m experiment=digital_twins trial.follow=lagged  (a physics-time rule)
# Trial i of every cell of a pilot shares its seed, so assisted and solo trials pair.
#
# The cells run as 2 cell groups (one job per worker), each all 6 pilots × half of the assistants:
# every pilot and every assistant network is then evaluated once per update for all the cells it
# is in (the crash predictor once for all 66), which is what makes the grid fast; the runs, their
# names and resume keys are those of one job per cell. One group per pilot (pilot × all 22) was
# measured slower: each assistant then runs once per cell. To run a subset:
#   python -m vip.run -m experiment=digital_twins 'pilots=[good_mars]' 'assistants=[none,sac]'
defaults:
  - override /crash_predictor: gru

experiment_name: digital_twins
trial:
  n_trials: 30
  duration_s: 30.0
  seed: 0
tracking:
  experiment: digital_twins
  log_plots: false             # phase plots are drawn by the report from the stored trial logs
  log_trial_metrics: false     # per-trial values stay in per_trial_metrics.csv, which the report reads: as
                               # MLflow metrics they were 450 rows per 30-trial cell, ~0.2 s of writes each
pilots: [good_vip, med_vip, bad_vip, good_mars, med_mars, bad_mars]

hydra:
  sweeper:
    params:
      assistants: >-
        [none,sac,ddpg,mlp_g_0.2,mlp_g_0.5,rnn_g_0.2,rnn_g_0.5,lstm_g_0.2,lstm_g_0.5,gru_g_0.3f0.1,gru_gmb_0.2],
        [sac_bc,ddpg_bc,sac_airl,mlp_g_0.3f0.1,mlp_gmb_0,rnn_g_0.3f0.1,rnn_gmb_0.2,lstm_g_0.3f0.1,lstm_gmb_0.2,gru_g_0.2,gru_g_0.5]
