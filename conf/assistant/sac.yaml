# SAC assistant: the model `python -m vip.train model=rl/sac` registers (the version its training
# profile's alias points at, @quick or @paper by `profile`; pin one with
# assistant.model=models:/vip-rl-sac/3). Acts at 50 Hz with its deterministic action on [cos θ, sin
# θ, ω]. Its hyper-parameters live in conf/model/rl/sac.yaml.
name: sac
_target_: vip.policies.rl.registered
model: models:/vip-rl-sac@${profile}
train_command: python -m vip.train model=rl/sac   # named in the error when the model is missing
sample_rate_hz: 50.0
