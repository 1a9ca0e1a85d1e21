# SAC-AIRL assistant: imitation's AIRL with a SAC generator, learned from the Good experts'
# balancing rows.   python -m vip.train model=rl/sac_airl [profile=paper]   (needs data.mars.*)
defaults:
  - /model_parts/rl_env@_here_
  - _self_

name: sac_airl
trainer: vip.training.rl.train
algo: sac_airl
registered_name: vip-rl-sac_airl
env:
  n_envs: 8                    # vectorised generator envs (REF: 8)
action_noise_sigma: 0.1        # the generator's NormalActionNoise(0, σ)
hyperparams:                   # the generator: stable_baselines3.SAC(...)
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
  next_state: recorded         # recorded (REF) | env: replay each expert step through the training physics
airl:                          # imitation.algorithms.adversarial.airl.AIRL(...)
  demo_batch_size: 64
  gen_replay_buffer_capacity: 2048
  n_disc_updates_per_round: 4
  gen_train_timesteps: 256     # env steps per round (all envs); imitation's default is one vector step
  allow_variable_horizon: true # episodes end at crashes
  disc_opt_kwargs: null        # Adam defaults
  reward_net:                  # imitation.rewards.reward_nets.BasicShapedRewardNet(...)
    normalize_input_layer: RunningNorm
  # The generator that is registered: AIRL's generator does not improve monotonically (quick, seed 0:
  # 24 576 steps 7.3°, 32 768 6.0°, 40 960 9.5°; paper, 150 000 steps trained straight through: 120
  # crashes at 29°), so every `every_timesteps` it flies a short validation solo (its own seed, not the
  # solo check's) and the best flight — fewest crashes, then smallest mean |θ| — is kept, the last
  # checkpoint included. every_timesteps: null registers the last generator.
  select:
    every_timesteps: 8192        # 32 rounds of gen_train_timesteps
    n_trials: 3
    duration_s: 30.0
    seed: 1000                   # the solo check (evaluate.seed) flies other trials
budget:
  quick:
    timesteps: 32768           # 128 rounds; seed 0: 16 384 → 23.5° (fails), 24 576 → 7.3°, 32 768 → 6.0° (seed 1: 8.1°), 40 960 → 9.5°
  paper:
    timesteps: 150000          # REF: 300 000 (~2× the time; halved to fit the 45-min paper profile)
evaluate:                      # after training: the policy flies solo in the engine
  n_trials: 10
  duration_s: 30.0
  seed: 0
  max_crashes: 1                # solo check (run and version tag vip.solo_check): at most this many crashes
  max_mean_abs_theta_deg: 15.0  # ... and a mean |θ| of at most this; a failed check is logged, not fatal
curves:
  rolling_episodes: 10         # window of train/crash_rate
  flush_every_episodes: 10     # MLflow writes are batched
