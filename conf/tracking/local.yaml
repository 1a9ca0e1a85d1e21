# MLflow store on this machine (relative paths are taken from the directory you run in).
uri: sqlite:///outputs/mlflow.db
artifact_root: outputs/mlartifacts
experiment: vip
registry_uri: ${oc.env:VIP_REGISTRY_URI,null}   # model registry; null = the tracking store
log_trials: true               # per-step trial logs (parquet, zstd) as artifacts
log_plots: true                # phase plot per cell
log_trial_metrics: true        # per-trial values as metrics trial_<metric> (step = trial); always in per_trial_metrics.csv
