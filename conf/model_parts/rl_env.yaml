# The training environment every RL/imitation assistant shares (model=rl/<kind>): vip/Balance-v0,
# Eq. 1's reward, 30-s episodes from a random start. A kind's file overrides what differs (AIRL: 8 envs).
env:
  id: vip/Balance-v0
  n_envs: 1
  kwargs:                      # vip.envs.BalanceEnv; the physics preset is the run's `physics` group
    control_dt_s: 0.02         # 50 Hz: one action held over 4 physics steps of 5 ms
    max_episode_steps: 1500    # truncation: 30 s
    reset_theta_deg: 60.0      # start θ ~ U(±60°)
    reset_omega_deg_s: 300.0   # start ω ~ U(±300 °/s)
    safe_theta_deg: 30.0       # Eq. 1: no cost inside ±30°
    omega_cost: 0.1            # Eq. 1: −(θ² + 0.1 ω² + 0.01 d²)
    deflection_cost: 0.01
    omega_limit_rad_s: 20.0    # observation bound only (unreachable inside ±60°)
