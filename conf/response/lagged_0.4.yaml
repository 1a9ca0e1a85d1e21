# @package trial
# Physics-time rule: every accepted step executes the suggestion issued τ = 0.4 ± 0.05 s earlier
follow: lagged
reaction_delay_s: 0.4
reaction_delay_jitter_s: 0.05
