# @package trial
# REF's rule at its frame cap: 0.4 ± 0.05 s of a 60-frames/s clock, one 5-ms step per frame (0.12 s of pendulum time)
follow: ref
reaction_delay_s: 0.4
reaction_delay_jitter_s: 0.05
ref_frame_rate_hz: 60.0
