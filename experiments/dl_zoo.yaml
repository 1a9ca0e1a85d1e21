# @package _global_
# The deep-learning zoo on MARS data: 40 models, 4 architectures × 10 cells.
#   python -m vip.train -m experiment=dl_zoo                  # quick budgets (profile=quick)
#   python -m vip.train -m experiment=dl_zoo profile=paper    # the study's 40 models (~1 h on 2 cores)
#
# Cells per architecture: windows {0.2 s, 0.3 s → 0.1 s ahead, 0.5 s} × subsets {Good, Medium, Bad}
# (36 models) + the Good+Medium+Bad model at the architecture's default window (0 s for the MLP,
# 0.2 s for RNN/LSTM/GRU): 40 in all. The paper's "40 models" over "MLP/RNN/LSTM/GRU × windows
# {0 (MLP only), 0.2, 0.3, 0.5} × 5 subsets" cannot be the full product (that is 65); this grid
# holds every model the study uses: the three twin exemplars (LSTM-G-0.2, GRU-M-0.3f0.1,
# MLP-B-0.5), the 16 DL assistant candidates and Medium/Bad models of every kind for the k-means
# pilot selection. Any other cell trains with one command, e.g.
#   python -m vip.train model=dl/lstm model.subset=good_med model.window_s=0.5
# A basic sweep is a product, so the 10 cells are a table indexed by `zoo.cell`.
zoo:
  cell: good_w02
  gmb_window_s: {mlp: 0.0, rnn: 0.2, lstm: 0.2, gru: 0.2}
  cells:
    good_w02:    {window_s: 0.2, future_s: 0.0, subset: good}
    good_w03f01: {window_s: 0.3, future_s: 0.1, subset: good}
    good_w05:    {window_s: 0.5, future_s: 0.0, subset: good}
    med_w02:     {window_s: 0.2, future_s: 0.0, subset: med}
    med_w03f01:  {window_s: 0.3, future_s: 0.1, subset: med}
    med_w05:     {window_s: 0.5, future_s: 0.0, subset: med}
    bad_w02:     {window_s: 0.2, future_s: 0.0, subset: bad}
    bad_w03f01:  {window_s: 0.3, future_s: 0.1, subset: bad}
    bad_w05:     {window_s: 0.5, future_s: 0.0, subset: bad}
    gmb:         {window_s: "${zoo.gmb_window_s.${model.arch}}", future_s: 0.0, subset: good_med_bad}
model:
  window_s: ${zoo.cells.${zoo.cell}.window_s}
  future_s: ${zoo.cells.${zoo.cell}.future_s}
  subset: ${zoo.cells.${zoo.cell}.subset}
  progress: false              # one line per model instead of interleaved bars from 2 workers
hydra:
  launcher:
    n_jobs: 2
  sweeper:
    params:
      model: dl/mlp,dl/rnn,dl/lstm,dl/gru
      zoo.cell: good_w02,good_w03f01,good_w05,med_w02,med_w03f01,med_w05,bad_w02,bad_w03f01,bad_w05,gmb
