# Any stable-baselines3 zip with the RL contract (observation [cos θ, sin θ, ω] in rad and rad/s,
# action in [−1, 1] in the VIP sign, 50 Hz), e.g. a published model:
#   python -m vip.run assistant=external assistant.path=/path/model.zip assistant.algo=sac
name: external
_target_: vip.policies.rl.external
path: null                     # the .zip
algo: sac                      # sac | ddpg | td3 | ppo | a2c
sample_rate_hz: 50.0
