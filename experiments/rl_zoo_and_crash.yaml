# @package _global_
# The five RL / imitation assistants and the crash predictor in one sweep, longest job first:
#   python -m vip.train -m experiment=rl_zoo_and_crash [profile=paper]
# Why one sweep: the crash predictor trains on one thread for minutes; on its own it leaves the
# second core idle, here it runs beside the assistants (make models).
defaults:
  - override /model: crash/gru   # composes on its own; the sweep below sets each job's model
experiment_name: rl_zoo_and_crash
hydra:
  sweeper:
    params:
      model: crash/gru,rl/sac,rl/ddpg,rl/sac_bc,rl/ddpg_bc,rl/sac_airl
