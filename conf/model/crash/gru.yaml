# Crash predictor (Wang et al. 2022): 2 stacked GRU(100) → dropout 0.5 → dense 100 ReLU → sigmoid,
# [ω, θ, d, destab] over the last 1.0 s at 50 Hz, predicting a crash within the next 0.8 s.
#   python -m vip.train model=crash/gru profile=quick|paper
name: crash_gru
trainer: vip.training.crash.trainer
registered_name: vip-crash-gru   # the trainer also sets the alias <profile> (models:/vip-crash-gru@paper)
source: mars                     # which data.<source>.path to read (MARS format, 50 Hz)

window:
  window_s: 1.0                  # 50 samples at 50 Hz (the engine's crash-predictor window)
  horizon_s: 0.8                 # label: a crash within this long after the window's newest sample
  step_s: 0.2                    # rolling step between training windows (Wang et al.: 200 ms)
  sample_rate_hz: 50.0
  censored: drop                 # windows whose horizon runs past a non-crash segment end: drop | negative
  pad_start: true                # window a segment's first second too, padded with the reset state as the engine does

split:
  test_people_frac: 0.2          # held-out people (never seen in training or early stopping)
  val_people_frac: 0.1           # of all people, for early stopping (Wang et al.: VAL_SIZE 0.1)
  stratify: proficiency          # stratify people by this column when the frame has it (null: no)

architecture:
  hidden: 100
  layers: 2
  dropout: 0.5
  dense: 100

optim:
  lr: 1.0e-3                     # Adam, β (0.9, 0.999) as in the Keras original
  batch_size: 256

# Class imbalance (~1 positive per 10-20 windows) is handled by *sampling*: every epoch draws
# windows_per_epoch training windows with replacement so that positives make up positive_share
# of the draws; the loss is unweighted. Probabilities therefore refer to a balanced prior (as
# with Keras class weights); the reliability plot shows it against the held-out base rate.
imbalance:
  method: sampling
  positive_share: 0.5

threshold: 0.8                   # the gate's alarm threshold (strict >), for FPR and prevention
recalls: [0.85, 0.90, 0.95, 0.99]
prevention_leads_s: [0.0, 0.4]   # an alarm at least this long before the crash (immediate / human reaction)
threads: 1                       # torch threads (2 shared cores: one per job)

# Budgets. Wall times measured on 2 shared cores (see the issue note); an epoch is
# windows_per_epoch sampled windows, then a validation pass; stop after `patience` epochs
# without a better validation ROC-AUC or after max_epochs. Budgets are counted in epochs, not wall
# time, so equal seeds give equal models on any machine; max_minutes (null = off) is a safety cap
# whose use makes the result depend on the machine's speed.
profiles:
  quick:
    windows_per_epoch: 12000
    max_epochs: 11               # ≈ 75 s of training on one idle core
    patience: 3
    max_minutes: null
    max_val_windows: 4000
    max_test_windows: 20000
    max_prevention_crashes: 500  # held-out crashes analysed for prevention (seeded sample)
  paper:
    windows_per_epoch: 40000
    max_epochs: 20               # ≈ 7 min of training on one idle core
    patience: 6
    max_minutes: null
    max_val_windows: 12000
    max_test_windows: 50000
    max_prevention_crashes: 1500
