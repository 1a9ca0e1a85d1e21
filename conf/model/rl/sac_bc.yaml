# SAC-BC assistant: behaviour cloning of a fresh SAC actor on the Good experts' balancing rows
# (obs [cos θ, sin θ, ω] → d in the VIP sign), saved as a normal SB3 SAC model; no RL afterwards (REF).
#   python -m vip.train model=rl/sac_bc [profile=paper]   (needs data.mars.path / proficiency_path)
defaults:
  - /model_parts/rl_env@_here_
  - _self_

name: sac_bc
trainer: vip.training.rl.train
algo: sac_bc
registered_name: vip-rl-sac_bc
action_noise_sigma: 0.1        # only stored with the student (it is never trained by RL here)
hyperparams:                   # the student, as in model=rl/sac; stable_baselines3.SAC(...)
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 100
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  target_entropy: auto         # −dim(action) = −1
  use_sde: false
  policy_kwargs:
    net_arch: [256, 256]
experts:                       # Good people's balancing rows of the MARS-format file (data.mars.*)
  proficiency: Good
  phase: 3
bc:                            # REF: MSE, Adadelta lr 1.0, StepLR γ 0.7 per epoch, batch 64, 80/20 split
  optimizer: Adadelta
  learning_rate: 1.0
  lr_gamma_per_epoch: 0.7
  batch_size: 64
  test_batch_size: 1000
  test_fraction: 0.2
  stochastic: false            # true: regress SAC's reparameterised sample (REF) instead of its mean
budget:
  quick:
    epochs: 2
    max_transitions: 60000     # a random subset of the expert rows
  paper:
    epochs: 10                 # REF: 100 (StepLR 0.7 has shrunk the step 35 000× by epoch 30)
    max_transitions: 500000    # REF: all 757 k rows of its 4 experts; null = all (1.8 M synthetic)
evaluate:                      # after training: the policy flies solo in the engine
  n_trials: 10
  duration_s: 30.0
  seed: 0
  max_crashes: 1                # solo check (run and version tag vip.solo_check): at most this many crashes
  max_mean_abs_theta_deg: 15.0  # ... and a mean |θ| of at most this; a failed check is logged, not fatal
curves:
  rolling_episodes: 10         # window of train/crash_rate
  flush_every_episodes: 10     # MLflow writes are batched
