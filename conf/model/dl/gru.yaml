# GRU digital twin / assistant (vip.models.recurrent): 4 × 100 recurrent layers + FC [100, 100, 100].
#   python -m vip.train model=dl/gru model.subset=good model.window_s=0.2
name: dl-gru
trainer: vip.training.dl.trainer
arch: gru
hidden_size: 100
num_layers: 4
fc: [100, 100, 100]
dropout: 0.1                   # between recurrent layers and after each FC layer
activation: tanh
residual: true                 # predict the change from the newest deflection (false: the study's direct output)
head: mixture                  # mixture: a 5-Gaussian predictive distribution (twins sample it, assistants use its mean); point: the study's single value
n_components: 5
window_s: 0.2                  # seconds of past samples (0.2 → 11 samples at 50 Hz); 0.3, 0.5 in the zoo
future_s: 0.0                  # 0: predict the next sample; 0.1 with the 0.3-s window
subset: good                   # good | med | bad | good_med | good_med_bad
source: mars                   # mars | vip: which human data (data.<source>.path)
people_per_group: null         # null: everybody in the subset; the VIP twins use 3 per group
sample_rate_hz: null           # null: train at the data's own rate; else decimate to this rate (must divide it)
init_from: null                # null: fresh weights; models:/<name>/<version>: continue from that model (VIP twins)
variant: ""                    # name suffix for a second instance (e.g. the assistant copy of a pilot)
lr: 1.0e-3                     # Adam; loss: mixture NLL (head: mixture) or the study's Huber, delta 1 (head: point)
min_delta: 1.0e-4              # early stopping on validation NLL (mixture) or MAE (point)
validation_fraction: 0.1       # of each participant's trials (validation is not the test set)
test_fraction: 0.1
split_seed: 0                  # the trial split; `seed` (top level) seeds weights and sampling
pad: edge                      # windows reaching before a segment start repeat its first sample
progress: true                 # tqdm bar per epoch
# Sample budgets per profile. The study trained for up to 1000 epochs over every window (batch 10000,
# patience 50) on a GPU; on 2 CPU cores each epoch draws `samples_per_epoch` training windows instead.
#   quick: minutes for the whole zoo (CI, trying things out): each person's first 4 trials, rough models
#   paper: 200 000 windows per net at most, so the 40 MARS models + 3 VIP twins fit in ≤ 60 min on 2 cores
budget:
  quick: {max_trials_per_person: 4, samples_per_epoch: 2000, max_epochs: 3, patience: 1, batch_size: 250, eval_samples: 500, test_samples: 2000}
  paper: {max_trials_per_person: null, samples_per_epoch: 20000, max_epochs: 10, patience: 3, batch_size: 250, eval_samples: 4000, test_samples: 20000}
