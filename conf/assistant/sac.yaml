# SAC assistant: the model `python -m vip.train model=rl/sac` registers (newest version; pin one
# with assistant.model=models:/vip-rl-sac@paper or .../vip-rl-sac/3). Acts at 50 Hz with its
# deterministic action on [cos θ, sin θ, ω]. Its hyper-parameters live in conf/model/rl/sac.yaml.
name: sac
_target_: vip.policies.rl.registered
model: models:/vip-rl-sac
train_command: python -m vip.train model=rl/sac   # named in the error when the model is missing
sample_rate_hz: 50.0
