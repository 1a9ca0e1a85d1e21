# Appendix assistant LSTM-GM-0.2: LSTM trained on MARS Good+Medium data, 0.2-s window (one of the
# five extra assistants of experiments/digital_twins_full.yaml). Acts at the model's training rate
# (50 Hz) on its own window (vip.policies.dl): the version its training profile's alias points at
# (@quick or @paper, by `profile`); pin one with
# assistant.model=models:/vip-dl-lstm-good_med-w0.2-mars/<version>. Trained by `python -m vip.train
# -m experiment=dl_zoo_extra`.
name: lstm_gm_0.2
_target_: vip.policies.dl.dl_policy
model: models:/vip-dl-lstm-good_med-w0.2-mars@${profile}
train_command: python -m vip.train model=dl/lstm model.subset=good_med model.window_s=0.2   # named in the error when the model is missing
