# A shared MLflow tracking server (`make server` starts one on this machine: PostgreSQL backend,
# artifacts proxied by the server, so jobs need no shared filesystem for them).
#   export VIP_TRACKING_URI=http://tracking-host:5000
#   python -m vip.run -m experiment=smoke tracking=server
# The URI is read when each job composes its config: on a cluster, jobs inherit the variable from
# the submitting shell (sbatch exports the environment by default).
uri: ${oc.env:VIP_TRACKING_URI,http://127.0.0.1:5000}
artifact_root: null            # null: the server's default (mlflow-artifacts:/, uploaded over HTTP)
experiment: vip
log_trials: true               # per-step trial logs (parquet, zstd) as artifacts
log_plots: true                # phase plot per cell
log_trial_metrics: true        # per-trial values as metrics trial_<metric> (step = trial); always in per_trial_metrics.csv
