# Shared by the recurrent nets (model=dl/rnn|lstm|gru, vip.models.recurrent): 4 × 100 recurrent layers
# + FC [100, 100, 100], a 0.2-s window, and the recurrent budget.
defaults:
  - /model_parts/dl_common@_here_
  - _self_

hidden_size: 100
num_layers: 4
fc: [100, 100, 100]
dropout: 0.1                   # between recurrent layers and after each FC layer
window_s: 0.2                  # seconds of past samples (0.2 → 11 samples at 50 Hz); 0.3, 0.5 in the zoo
subset: good                   # good | med | bad | good_med | good_med_bad
# Sample budgets per profile. The study trained for up to 1000 epochs over every window (batch 10000,
# patience 50) on a GPU; on 2 CPU cores each epoch draws `samples_per_epoch` training windows instead.
#   quick: minutes for the whole zoo (CI, trying things out): each person's first 4 trials, rough models
#   paper: 200 000 windows per net at most, so the 40 MARS models + 3 VIP twins fit in ≤ 60 min on 2 cores
budget:
  quick: {max_trials_per_person: 4, samples_per_epoch: 2000, max_epochs: 3, patience: 1, batch_size: 250, eval_samples: 500, test_samples: 2000}
  paper: {max_trials_per_person: null, samples_per_epoch: 20000, max_epochs: 10, patience: 3, batch_size: 250, eval_samples: 4000, test_samples: 20000}
