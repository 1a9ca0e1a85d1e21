# An ideal PD corrector on the current state (vip.policies.analytic.PDAssistant).
name: pd
_target_: vip.policies.analytic.PDAssistant
kp: 0.3                        # per rad
kd: 0.12                       # per rad/s
sample_rate_hz: 50.0
