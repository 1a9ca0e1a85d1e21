# @package _global_
# The five extra DL assistants of the appendix grid (experiments/digital_twins_full.yaml):
# MLP/RNN/LSTM/GRU on Good+Medium data at each architecture's default window (0 s for the MLP,
# 0.2 s for the recurrent ones) and the window-0 MLP on Good data.
#   python -m vip.train -m experiment=dl_zoo_extra [profile=paper]
zoo:
  cell: gm
  gm_window_s: {mlp: 0.0, rnn: 0.2, lstm: 0.2, gru: 0.2}
  cells:
    gm:      {window_s: "${zoo.gm_window_s.${model.arch}}", future_s: 0.0, subset: good_med}
    good_w0: {window_s: 0.0, future_s: 0.0, subset: good}
model:
  window_s: ${zoo.cells.${zoo.cell}.window_s}
  future_s: ${zoo.cells.${zoo.cell}.future_s}
  subset: ${zoo.cells.${zoo.cell}.subset}
  progress: false
hydra:
  sweeper:
    params:
      model: dl/mlp,dl/rnn,dl/lstm,dl/gru
      zoo.cell: gm
