# DL assistant candidate GRU-G-0.3f0.1: GRU trained on MARS Good data, 0.3-s window, predicting 0.1
# s ahead. Suggests the deflection the network predicts a human of that data would make next; acts
# at the model's training rate (50 Hz) on its own window (vip.policies.dl). The version its training
# profile's alias points at (@quick or @paper, by `profile`); pin one with
# assistant.model=models:/vip-dl-gru-good-w0.3f0.1-mars/<version>. When this is the selected Good
# pilot's architecture, `python -m vip.select_pilots` adds a newer version retrained with another
# seed (the alias moves to it), so pilot (alias good_mars) and assistant are distinct networks.
name: gru_g_0.3f0.1
_target_: vip.policies.dl.dl_policy
model: models:/vip-dl-gru-good-w0.3f0.1-mars@${profile}
train_command: python -m vip.train model=dl/gru model.subset=good model.window_s=0.3 model.future_s=0.1   # named in the error when the model is missing
