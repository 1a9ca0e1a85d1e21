# Trials of one cell and the pilot's response to suggestions (paper §4.3).
n_trials: 3
duration_s: 30.0               # simulated seconds (6000 steps of 5 ms)
seed: 0                        # trial i of every cell of a pilot uses streams derived from (seed, i)
first_trial: 0                 # index of the first trial (for extending a cell with more trials)
acceptance_prob: 0.8           # P(the pilot executes the delayed suggestion) per step
reaction_delay_s: 0.4          # τ = reaction_delay_s + U(−jitter, +jitter), drawn per suggestion episode
                               # (follow=ref: on its frame clock, redrawn every step)
reaction_delay_jitter_s: 0.05
execution_noise: 0.05          # half-width of the uniform noise added to executed suggestions
follow: ref                    # ref: REF's queue state machine on a virtual frame clock (what the paper's
                               # numbers come from); lagged: each accepted step executes the suggestion
                               # issued τ earlier; onset: τ delays only the episode's start (vip.sim.trigger)
ref_frame_rate_hz: 60.0        # follow=ref: frames per second of REF's loop (its cap), one 5-ms step each
pilot_noise: null              # execution noise on the pilot's own actions in assisted cells
                               # (null: on under follow=ref, as REF does; off under lagged and onset)
assistant_evaluate: usable     # usable: a pure assistant (a network's mean, RL, PD) is evaluated only where the
                               # rule can execute its suggestion (NaN in the log elsewhere); gated: on every
                               # triggered step (more rows under onset and ref; the same under lagged);
                               # always: every update. The executed deflections are the same in all three.
