# DDPG assistant (stable-baselines3) on vip/Balance-v0.  python -m vip.train model=rl/ddpg [profile=paper]
# Hyper-parameters: REF's effective values (SB3 2.0 defaults, as read from the authors' saved model zips).
defaults:
  - /model_parts/rl_env@_here_
  - _self_

name: ddpg
trainer: vip.training.rl.train
algo: ddpg
registered_name: vip-rl-ddpg
action_noise_sigma: 0.1
hyperparams:                   # passed to stable_baselines3.DDPG(...)
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 1000000
  learning_starts: 100
  batch_size: 100
  tau: 0.005
  gamma: 0.99
  train_freq: [1, episode]     # train after every episode ...
  gradient_steps: -1           # ... with as many gradient steps as env steps it had
  policy_kwargs:
    net_arch: [400, 300]
budget:
  quick:
    timesteps: 3000
  paper:
    timesteps: 10000           # REF: 10 000 requested (11 111 done: it trains whole episodes)
evaluate:
  n_trials: 10
  duration_s: 30.0
  seed: 0
  max_crashes: 1                # solo check (run and version tag vip.solo_check): at most this many crashes
  max_mean_abs_theta_deg: 15.0  # ... and a mean |θ| of at most this; a failed check is logged, not fatal
curves:
  rolling_episodes: 10
  flush_every_episodes: 10
