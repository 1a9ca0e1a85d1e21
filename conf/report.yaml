# Tables, statistics and figures from the MLflow store: python -m vip.report [study=human_ai]
defaults:
  - tracking: local
  - _self_

study: digital_twins           # digital_twins (the grid) | human_ai (the human-subject study)
out_dir: outputs/reports
filter: ""                     # extra MLflow filter, e.g. "tags.`vip.sweep_id` = '...'"
trace_assistants: [ddpg, lstm_g_0.2]   # Fig. 1 style deflection traces (those present in the store)
trace_person: human_good               # the synthetic person shown beside them
human_ai_root: outputs/human_ai

hydra:
  run:
    dir: outputs/report-runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
