# Appendix assistant MLP-G-0: MLP trained on MARS Good data, current sample only (one of the five
# extra assistants of experiments/digital_twins_full.yaml). Acts at the model's training rate (50
# Hz) on its own window (vip.policies.dl): the version its training profile's alias points at
# (@quick or @paper, by `profile`); pin one with
# assistant.model=models:/vip-dl-mlp-good-w0-mars/<version>. Trained by `python -m vip.train -m
# experiment=dl_zoo_extra`.
name: mlp_g_0
_target_: vip.policies.dl.dl_policy
model: models:/vip-dl-mlp-good-w0-mars@${profile}
train_command: python -m vip.train model=dl/mlp model.subset=good model.window_s=0   # named in the error when the model is missing
