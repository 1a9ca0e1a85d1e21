# A delayed, noisy PD pilot (vip.policies.analytic.PDPilot): d = −(kp·θ + kd·ω)(t − delay) + noise.
name: pd
_target_: vip.policies.analytic.PDPilot
kp: 0.6                        # per rad
kd: 0.2                        # per rad/s
delay_s: 0.3                   # sensing delay; balancing gets harder towards √(2/k_g) ≈ 0.52 s
noise_sd: 0.1                  # Gaussian motor noise (deflection units)
sample_rate_hz: 50.0
