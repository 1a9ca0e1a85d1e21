# @package trial
# Physics-time rule: τ = 0.1 ± 0.05 s delays the episode's start, then the current suggestion
follow: onset
reaction_delay_s: 0.1
reaction_delay_jitter_s: 0.05
