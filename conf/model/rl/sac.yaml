# SAC assistant (stable-baselines3) on vip/Balance-v0.  python -m vip.train model=rl/sac [profile=paper]
# Hyper-parameters: REF's effective values (SB3 2.0 defaults, as read from the authors' saved model zips).
defaults:
  - /model_parts/rl_env@_here_
  - _self_

name: sac
trainer: vip.training.rl.train
algo: sac                      # sac | ddpg | sac_bc | ddpg_bc | sac_airl
registered_name: vip-rl-sac
action_noise_sigma: 0.1        # NormalActionNoise(0, σ)
hyperparams:                   # passed to stable_baselines3.SAC(...)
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
budget:                        # selected by `profile`
  quick:
    timesteps: 3000
  paper:
    timesteps: 10000           # REF
evaluate:                      # after training: the policy flies solo in the engine
  n_trials: 10
  duration_s: 30.0
  seed: 0
  max_crashes: 1                # solo check (run and version tag vip.solo_check): at most this many crashes
  max_mean_abs_theta_deg: 15.0  # ... and a mean |θ| of at most this; a failed check is logged, not fatal
curves:
  rolling_episodes: 10         # window of train/crash_rate
  flush_every_episodes: 10     # MLflow writes are batched
