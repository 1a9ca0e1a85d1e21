# @package _global_
# The appendix grid: the digital-twins study with all 26 assistants (the 21 of
# experiments/digital_twins.yaml plus the Good+Medium DL models and the window-0 Good MLP),
# as 2 cell groups of all 6 pilots × half of the assistants (see digital_twins.yaml).
#   python -m vip.train -m experiment=dl_zoo_extra             # trains the five extra assistants
#   python -m vip.train model=dl/mlp model.subset=good model.window_s=0
#   python -m vip.run -m experiment=digital_twins_full          (make grid-full)
defaults:
  - digital_twins
  - _self_

experiment_name: digital_twins_full
hydra:
  sweeper:
    params:
      assistants: >-
        [none,sac,ddpg,mlp_g_0.2,mlp_g_0.5,rnn_g_0.2,rnn_g_0.5,lstm_g_0.2,lstm_g_0.5,gru_g_0.3f0.1,gru_gmb_0.2,
        lstm_gm_0.2,mlp_g_0],
        [sac_bc,ddpg_bc,sac_airl,mlp_g_0.3f0.1,mlp_gmb_0,rnn_g_0.3f0.1,rnn_gmb_0.2,lstm_g_0.3f0.1,lstm_gmb_0.2,gru_g_0.2,gru_g_0.5,
        rnn_gm_0.2,gru_gm_0.2,mlp_gm_0]
