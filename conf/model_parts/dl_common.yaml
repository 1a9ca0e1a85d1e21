# Shared by every DL digital twin / assistant (model=dl/mlp|rnn|lstm|gru): what a net learns from,
# its head and how it is fitted. An architecture's file sets its layers, window and budget.
trainer: vip.training.dl.trainer
activation: tanh
residual: true                 # predict the change from the newest deflection (false: the study's direct output)
head: mixture                  # mixture: a 5-Gaussian predictive distribution (twins sample it, assistants use its mean); point: the study's single value
n_components: 5
future_s: 0.0                  # 0: predict the next sample; 0.1 with the 0.3-s window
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
