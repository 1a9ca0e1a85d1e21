# MLP digital twin / assistant (vip.models.mlp): [θ, ω, d] of every window sample, flattened.
#   python -m vip.train model=dl/mlp model.subset=bad model.window_s=0.5
name: dl-mlp
trainer: vip.training.dl.trainer
arch: mlp
hidden: [100, 100, 100]
activation: tanh
residual: true                 # predict the change from the newest deflection (false: the study's direct output)
head: mixture                  # mixture: a 5-Gaussian predictive distribution (twins sample it, assistants use its mean); point: the study's single value
n_components: 5
window_s: 0.0                  # 0: the current sample only (MLP-GMB-0); 0.2, 0.3, 0.5 in the zoo
future_s: 0.0                  # 0: predict the next sample; 0.1 with the 0.3-s window
subset: good_med_bad           # good | med | bad | good_med | good_med_bad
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
#   An MLP trains ~40× faster than the recurrent nets on a CPU, so it gets full passes over the data:
#   quick: ~10 s per model, every trial (a sampling twin needs ~1 M windows to stop crashing)
#   paper: up to 25 passes of ≤ 300 000 windows
budget:
  quick: {max_trials_per_person: null, samples_per_epoch: 100000, max_epochs: 8, patience: 2, batch_size: 250, eval_samples: 2000, test_samples: 2000}
  paper: {max_trials_per_person: null, samples_per_epoch: 300000, max_epochs: 25, patience: 3, batch_size: 250, eval_samples: 10000, test_samples: 20000}
