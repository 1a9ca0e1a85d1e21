# @package _global_
# The five RL / imitation assistants and the crash predictor in one sweep, longest jobs first:
#   python -m vip.train -m experiment=rl_zoo_and_crash [profile=paper]
# Why one sweep: the crash predictor trains on one thread for minutes; on its own it leaves the
# second core idle, here it runs beside the assistants (make models).
# Why this order: the workers take the jobs in it, so the two longest (the crash predictor, SAC-AIRL)
# start at once and the short ones fill in after them. Measured, quick, 2 workers: crash predictor
# 185 s, SAC-AIRL 122 s, SAC 93 s, DDPG 36 s, SAC-BC 14 s, DDPG-BC 13 s; with SAC-AIRL last the
# sweep took 278 s, one core idle for its last 93; in this order 246 s. Each job is seeded on its
# own, so the order changes no model (retrained in this order: every tensor and every training
# metric of the six models identical).
defaults:
  - override /model: crash/gru   # composes on its own; the sweep below sets each job's model
experiment_name: rl_zoo_and_crash
hydra:
  sweeper:
    params:
      model: crash/gru,rl/sac_airl,rl/sac,rl/ddpg,rl/sac_bc,rl/ddpg_bc
