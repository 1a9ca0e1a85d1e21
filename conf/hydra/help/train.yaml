# `python -m vip.train --help` (selected in conf/train.yaml; also printed by vip.cli.app_help when
# `model` is unset). No "$" in the text: Hydra fills $-names (string.Template).
app_name: vip.train
header: "vip.train: train one model and register it in the MLflow model registry"
footer: "The composed config: --cfg job. Hydra's own flags: --hydra-help."
template: |-
  ${hydra.help.header}

  Each model config names its trainer, which runs inside an MLflow run opened here (in the
  experiment training, named after the model it registers), logs its curves and metrics, and
  registers the model (vip-dl-*, vip-rl-*, vip-crash-gru) with the alias of its profile: configs
  name it models:/<name>@quick or @paper. A model already trained with the same config is
  skipped (force=true retrains it).

  Usage: python -m vip.train [-m] model=<kind>/<name> [group=option ...] [key=value ...]

  Config groups (group=option, conf/<group>/<option>.yaml):
    model       required: dl/mlp dl/rnn dl/lstm dl/gru | rl/sac rl/sac_airl rl/sac_bc rl/ddpg
                rl/ddpg_bc | crash/gru
    data        default (data.mars.path, data.vip.path: the MARS and VIP files)
    physics     pyvip (default) | mars | mars_device
    tracking    local (default: sqlite outputs/mlflow.db) | server (VIP_TRACKING_URI)
    experiment  a sweep: dl_zoo, dl_zoo_extra, rl_zoo, rl_zoo_and_crash
    hydra/launcher   joblib2 (default: 2 workers) | local | slurm

  Key overrides:
    profile=quick      quick: minutes | paper: the study's training budgets (and the alias)
    seed=0             training seed
    force=true         retrain even if a FINISHED run with the same config exists
    model.subset=good model.window_s=0.2   DL zoo: proficiency subset and input window

  Examples:
    python -m vip.train model=rl/sac profile=quick
    python -m vip.train -m experiment=dl_zoo

  ${hydra.help.footer}
