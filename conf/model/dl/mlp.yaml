# MLP digital twin / assistant (vip.models.mlp): [θ, ω, d] of every window sample, flattened.
#   python -m vip.train model=dl/mlp model.subset=bad model.window_s=0.5
defaults:
  - /model_parts/dl_common@_here_
  - _self_

name: dl-mlp
arch: mlp
hidden: [100, 100, 100]
window_s: 0.0                  # 0: the current sample only (MLP-GMB-0); 0.2, 0.3, 0.5 in the zoo
subset: good_med_bad           # good | med | bad | good_med | good_med_bad
# Sample budgets per profile. The study trained for up to 1000 epochs over every window (batch 10000,
# patience 50) on a GPU; on 2 CPU cores each epoch draws `samples_per_epoch` training windows instead.
#   An MLP trains ~40× faster than the recurrent nets on a CPU, so it gets full passes over the data:
#   quick: ~10 s per model, every trial (a sampling twin needs ~1 M windows to stop crashing)
#   paper: up to 25 passes of ≤ 300 000 windows
budget:
  quick: {max_trials_per_person: null, samples_per_epoch: 100000, max_epochs: 8, patience: 2, batch_size: 250, eval_samples: 2000, test_samples: 2000}
  paper: {max_trials_per_person: null, samples_per_epoch: 300000, max_epochs: 25, patience: 3, batch_size: 250, eval_samples: 10000, test_samples: 20000}
