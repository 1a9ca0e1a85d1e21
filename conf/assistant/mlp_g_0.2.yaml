# DL assistant candidate MLP-G-0.2: MLP trained on MARS Good data, 0.2-s window (11 samples at 50
# Hz). Suggests the deflection the network predicts a human of that data would make next; acts at
# the model's training rate (50 Hz) on its own window (vip.policies.dl). The version its training
# profile's alias points at (@quick or @paper, by `profile`); pin one with
# assistant.model=models:/vip-dl-mlp-good-w0.2-mars/<version>. When this is the selected Good
# pilot's architecture, `python -m vip.select_pilots` adds a newer version retrained with another
# seed (the alias moves to it), so pilot (alias good_mars) and assistant are distinct networks.
name: mlp_g_0.2
_target_: vip.policies.dl.dl_policy
model: models:/vip-dl-mlp-good-w0.2-mars@${profile}
train_command: python -m vip.train model=dl/mlp model.subset=good model.window_s=0.2   # named in the error when the model is missing
