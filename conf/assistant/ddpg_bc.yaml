# DDPG-BC assistant (behaviour cloning of the Good experts): the model `python -m vip.train
# model=rl/ddpg_bc` registers (the version its training profile's alias points at, @quick or @paper
# by `profile`; pin one with assistant.model=models:/vip-rl-ddpg_bc/3). Acts at 50 Hz with its
# deterministic action on [cos θ, sin θ, ω]. Its hyper-parameters live in
# conf/model/rl/ddpg_bc.yaml.
name: ddpg_bc
_target_: vip.policies.rl.registered
model: models:/vip-rl-ddpg_bc@${profile}
train_command: python -m vip.train model=rl/ddpg_bc   # named in the error when the model is missing
sample_rate_hz: 50.0
