# Tables, statistics and figures from the MLflow store: python -m vip.report
# The human-subject study's report instead, from its trial files: python -m vip.report study=human_ai
# (study=hitl_sim for the simulated study of `make hitl-sim`; study.out_dir=... for another folder).
defaults:
  - tracking: local
  - study: null                # null: the digital-twins grid | a conf/study option: that study, from study.out_dir
  - _self_
  - override hydra/help: report       # python -m vip.report --help (conf/hydra/help/report.yaml)

tracking:
  experiment: digital_twins    # the grid's MLflow experiment (experiments/digital_twins.yaml)
sensitivity_experiment: digital_twins_sensitivity   # its report goes to <out_dir>/sensitivity when present
report_experiment: reports     # the MLflow experiment of the report's own run (tables and figures as artifacts)
out_dir: outputs/reports
filter: ""                     # extra MLflow filter, e.g. "tags.`vip.sweep_id` = '...'"
alpha: 0.05                    # significance level of every '*', Holm count and verdict of the report
compare_to: null               # another report folder (e.g. the paper profile's outputs/reports): profile_agreement.md compares signs
paper_n_trials: 3              # the paper's trials per cell: Table 3 is also given on each cell's first this many
alike_within: 0.35             # relative solo difference up to which two twins count as "roughly consistent"
assistant_families:            # family → module of an assistant's `_target_` ("RL beats DL" compares them)
  rl: vip.policies.rl
  dl: vip.policies.dl
trace_assistants: [ddpg, lstm_g_0.2]   # Fig. 1 style deflection traces (those present in the store)
trace_person: human_good               # the synthetic person shown beside them

hydra:
  run:
    dir: outputs/report-runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
