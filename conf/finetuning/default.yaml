# @package _global_
# How vip.finetune refits a study assistant on its coaching disagreements: the training target,
# the fit's budget per kind of assistant and the solo flights before/after. At the top level of
# conf/finetune.yaml (`bc.epochs=20`), under `finetune` in conf/hitl_sim.yaml (`finetune.bc.epochs=20`).
target: model_flipped          # model_flipped: −model_action (REF's study notebook) | human: the person's input
seed: 0

bc:                            # rl: behaviour cloning of the SB3 actor toward the person's direction
  optimizer: Adam              # REF: Adadelta lr 1e-5 with StepLR 0.7 (its updates were negligible)
  learning_rate: 1.0e-4
  epochs: 20
  batch_size: 64
airl:                          # sac_airl: further AIRL rounds on the samples (REF: 100 timesteps, fresh reward net)
  learning_rate: 1.0e-4        # the generator's (REF set an attribute that had no effect)
  timesteps: 2048
  n_envs: 8
  demo_batch_size: 64
  gen_replay_buffer_capacity: 2048
  n_disc_updates_per_round: 4
  gen_train_timesteps: 256
  env: {control_dt_s: 0.02, max_episode_steps: 1500, reset_theta_deg: 60.0, reset_omega_deg_s: 300.0}
dl:                            # dl: supervised fine-tuning (REF: Huber, Adam, batch 16, lr grid 1e-3…1e-5)
  learning_rate: 1.0e-4
  epochs: 20
  batch_size: 16
pd:                            # pd: ridge refit of (kp, kd) toward the targets
  ridge: 10.0                  # per sample, shrinkage toward the original gains (1.0 let disagreement-only data flip kd)
evaluate:                      # before/after: the assistant flies solo in the engine
  n_trials: 5
  duration_s: 30.0
  seed: 0
