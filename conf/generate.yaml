# Synthetic human population → the published MARS and VIP files (python -m vip.data.generate).
#   python -m vip.data.generate                      # full size, seed 0, into outputs/data
#   python -m vip.data.generate size=quick seed=3 out_dir=/tmp/data
defaults:
  - physics@mars_physics: mars_device  # physics of the MARS-format file: the MARS with its control box's
  - _self_                             #   acceleration/velocity limits; physics@mars_physics=mars: without them
  - override hydra/help: generate                # python -m vip.data.generate --help

size: full            # quick | full
seed: 0               # population seed: per-person parameters and every trial's noise
out_dir: outputs/data # writes <out_dir>/mars/{data_all,overall_proficiency}.csv and
                      #        <out_dir>/vip/{vip_data_all,vip_overall_proficiency}.csv
pilot_rate_hz: 50.0   # the synthetic people's update rate (their delays are in seconds)

sizes:
  full:
    mars:
      people: null    # all 34 (9 Good / 17 Medium / 8 Bad)
      days: 2
      trials_per_day: 20
      duration_s: 100.0   # balancing time per trial, mars physics, logged at 50 Hz
      pre_trial_s: 1.0    # phase-1 rows before balancing starts
      reset_s: 0.5        # phase-1 rows after each crash (phase-4) row
    vip:
      people: null    # all 31 (S1…S31; 10 Good / 11 Medium / 10 Bad)
      trials: 12
      duration_s: 30.0    # pyvip physics, logged at 200 Hz
  quick:
    mars:
      people: {good: 2, medium: 2, bad: 2}
      days: 1
      trials_per_day: 2
      duration_s: 20.0
      pre_trial_s: 1.0
      reset_s: 0.5
    vip:
      people: {good: 2, medium: 2, bad: 2}
      trials: 2
      duration_s: 10.0

hydra:
  run:
    dir: outputs/generate/${now:%Y-%m-%d}/${now:%H-%M-%S}
  output_subdir: null
  job:
    chdir: false
