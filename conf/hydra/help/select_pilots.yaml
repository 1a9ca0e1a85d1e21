# `python -m vip.select_pilots --help` (selected in conf/select_pilots.yaml). No "$" in the text:
# Hydra fills $-names (string.Template) and would fail on any other.
app_name: vip.select_pilots
header: "vip.select_pilots: pick the digital-twin pilots from the DL zoo, train the VIP twins, report their fidelity"
footer: "The composed config: --cfg job. Hydra's own flags: --hydra-help."
template: |-
  ${hydra.help.header}

  Stages (stages=[...], in this order): select: every MARS zoo model flies solo, k-means (k = 3)
  labels the clusters by the paper's rule, each group's exemplar is the matching-subset model
  nearest its synthetic people (confirmed on longer flights at each sampling spread) → aliases
  good_mars, med_mars, bad_mars | twins: VIP twins warm-started from the MARS twins → good_vip,
  med_vip, bad_vip | assistant: the Good architecture retrained (seed + 1) as the assistant
  instance | fidelity: each twin beside its group's people. Each twin role version carries its
  twin card (network, spread), which the pilot configs read. Report:
  outputs/reports/pilot_selection.md (+ pilot_features.csv), logged to a run in the MLflow
  experiment training. Models already trained with the same config are reused, and a selection
  with the same settings, zoo versions and data as a FINISHED one is skipped (its report put back).

  Usage: python -m vip.select_pilots [group=option ...] [key=value ...]

  Config groups (group=option, conf/<group>/<option>.yaml):
    physics    pyvip (default) | mars | mars_device: every solo flight and training
    data       default (data.mars.path, data.vip.path: the files the twins train on)
    tracking   local (default: sqlite outputs/mlflow.db) | server (VIP_TRACKING_URI)
    inference  default: the solo flights' runtime, the cells' own (inference.runtime=auto | onnx | torch)

  Key overrides (defaults: conf/select_pilots.yaml):
    profile=quick           quick: minutes | paper: the study's training budgets (and the alias)
    stages=[select,twins,assistant,fidelity]   the stages to run
    n_trials=3              solo trials per zoo model for the clustering (paper: 3)
    confirm_trials=10       trials of the re-flown candidates, the VIP twins and the fidelity report
    confirm_top=3           candidates per group re-flown
    spreads=[1,0.875,0.75,0.625,0.5]   sampling spreads tried (SD scale of the twins' draws)
    vip_candidates=3        MARS candidates a VIP twin may be warm-started from, in turn
    vip_lr=3e-4             learning rate of the VIP twins
    tolerance=0.35          a twin passes within ±35 % of its people
    jobs=2                  worker processes of the solo flights (default: one per core)
    force=true              fly again although a selection with the same inputs is FINISHED (default: skipped)
    report=outputs/reports/pilot_selection.md
    train_overrides=[...]   extra vip.train overrides, e.g. '["model.budget.quick.max_epochs=2"]'

  Examples:
    python -m vip.select_pilots profile=paper
    python -m vip.select_pilots 'stages=[select]' jobs=2

  ${hydra.help.footer}
