# `python -m vip.report --help` (selected in conf/report.yaml). No "$" in the text: Hydra fills
# $-names (string.Template) and would fail on any other.
app_name: vip.report
header: "vip.report: the paper's tables, statistics and figures from the MLflow store"
footer: "The composed config: --cfg job. Hydra's own flags: --hydra-help."
template: |-
  ${hydra.help.header}

  Reads the FINISHED cell runs of an experiment and writes to out_dir: Table 1 (solo pilots),
  Table 3 (assisted − solo, paired t-tests with Holm correction, d_z, bootstrap 95 % CIs) long,
  wide and in the paper's layout, the assistants' ranking, Table 3 at n = 3 beside the full n,
  the agreement with the paper, the sensitivity experiment's table and figure, and figures
  (heatmaps, a forest plot of the crash CIs, phase plots, deflection traces, P(destab.) vs |θ|).
  Tables as .md, .csv and .tex; figures as 200-dpi PNGs; all of them also logged to a run of the
  MLflow experiment reports (report_experiment).

  Usage: python -m vip.report [group=option ...] [key=value ...]

  Config groups (group=option, conf/<group>/<option>.yaml):
    tracking   local (default: sqlite outputs/mlflow.db) | server (VIP_TRACKING_URI)
    study      none (default: the digital-twins grid) | human_ai | hitl_sim: that study's report,
               from the trial files in study.out_dir, to <out_dir>/<study>/

  Key overrides:
    tracking.experiment=digital_twins   the grid's MLflow experiment
    tracking.uri=sqlite:///outputs/mlflow.db tracking.artifact_root=outputs/mlartifacts   the store
    out_dir=outputs/reports             where the files go
    filter="params.`trial.follow` = 'lagged'"   extra MLflow filter of the cell runs
    alpha=0.05                          significance level of every '*', Holm count and verdict
    paper_n_trials=3                    Table 3 is also given on each cell's first n trials

  Examples:
    python -m vip.report
    python -m vip.report study=human_ai study.out_dir=outputs/human_ai

  ${hydra.help.footer}
