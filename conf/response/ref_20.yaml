# @package trial
# REF's rule on a slow machine: 20 frames/s (0.4 s of clock = 8 frames = 0.04 s of pendulum time)
follow: ref
reaction_delay_s: 0.4
reaction_delay_jitter_s: 0.05
ref_frame_rate_hz: 20.0
