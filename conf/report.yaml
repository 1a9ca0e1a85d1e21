# Tables, statistics and figures from the MLflow store: python -m vip.report
# The human-subject study's report instead, from its trial files: python -m vip.report study=human_ai
# (study=hitl_sim for the simulated study of `make hitl-sim`; study.out_dir=... for another folder).
defaults:
  - tracking: local
  - study: null                # null: the digital-twins grid | a conf/study option: that study, from study.out_dir
  - _self_

out_dir: outputs/reports
filter: ""                     # extra MLflow filter, e.g. "tags.`vip.sweep_id` = '...'"
trace_assistants: [ddpg, lstm_g_0.2]   # Fig. 1 style deflection traces (those present in the store)
trace_person: human_good               # the synthetic person shown beside them

hydra:
  run:
    dir: outputs/report-runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
