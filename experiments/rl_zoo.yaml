# @package _global_
# Train all five RL / imitation assistants and register them (vip-rl-sac, vip-rl-ddpg, vip-rl-sac_bc,
# vip-rl-ddpg_bc, vip-rl-sac_airl):
#   python -m vip.train -m experiment=rl_zoo [profile=paper] [hydra.launcher.n_jobs=1]
# BC and AIRL read the experts from data.mars.* (python -m vip.data.generate first).
defaults:
  - override /model: rl/sac    # composes on its own; the sweep below sets each job's model
experiment_name: rl_zoo
hydra:
  sweeper:
    params:
      model: rl/sac,rl/ddpg,rl/sac_bc,rl/ddpg_bc,rl/sac_airl
