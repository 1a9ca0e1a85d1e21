# GRU digital twin / assistant (vip.models.recurrent): 4 × 100 recurrent layers + FC [100, 100, 100].
#   python -m vip.train model=dl/gru model.subset=good model.window_s=0.2
defaults:
  - /model_parts/dl_recurrent@_here_
  - _self_

name: dl-gru
arch: gru
