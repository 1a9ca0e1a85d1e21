# @package trial
# τ = 0: the pilot executes the current suggestion at once (lagged and onset coincide)
follow: lagged
reaction_delay_s: 0.0
reaction_delay_jitter_s: 0.0
