# Pick the digital-twin pilots from the DL zoo, train the VIP twins, report their fidelity:
#   python -m vip.select_pilots [profile=quick|paper] [key=value ...]   (see vip/select_pilots.py)
# Every setting of the selection lives here; vip.twins.stages.Settings checks them.
defaults:
  - physics: pyvip             # the physics every solo flight and every training of the selection uses
  - data: default              # the MARS and VIP files the VIP twins and the assistant instance train on
  - tracking: local
  - inference: default         # the runtime the solo flights evaluate the networks on: the cells' own
                               # (conf/inference/default.yaml), so a twin is measured as the grid flies it
  - _self_
  - override hydra/help: select_pilots   # python -m vip.select_pilots --help (conf/hydra/help/select_pilots.yaml)

profile: quick                 # budgets (and alias) of the models it trains: quick | paper
stages: [select, twins, assistant, fidelity]   # any of them, run in this order
n_trials: 3                    # solo trials per zoo model for the clustering (paper: 3)
confirm_trials: 10             # solo trials of the candidates re-flown, the VIP twins and the fidelity report
confirm_top: 3                 # candidates per group re-flown
spreads: [1.0, 0.875, 0.75, 0.625, 0.5]   # sampling spreads (SD scale) tried for each candidate and VIP twin
duration_s: 30.0               # of each solo trial
seed: 0                        # trial seed of the solo flights and training seed (the assistant instance: seed + 1)
population_seed: 0             # seed of the generated synthetic population
people_per_group: 3            # VIP people per group a VIP twin is trained on
vip_candidates: 3              # MARS candidates of a group a VIP twin may be warm-started from, in turn
vip_lr: 3.0e-4                 # learning rate of the VIP twins, which continue from the MARS twins
tolerance: 0.35                # a twin passes when crashes, % destab., mean |θ| and RMS ω are within ±35 % of its people
jobs: null                     # worker processes of the solo flights; null: one per core (the numbers do not depend on it)
force: false                   # fly again even if a selection with the same settings, zoo versions and data is FINISHED
                               # (and every twin alias is where it left it: vip.twins.resume)
report: outputs/reports/pilot_selection.md   # + pilot_features.csv beside it
train_overrides: []            # extra vip.train overrides of every model it trains, e.g. ["model.budget.quick.max_epochs=2"]
tracking:
  experiment: training         # its run beside the training runs (conf/train.yaml)

hydra:
  run:
    dir: outputs/select_pilots/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
