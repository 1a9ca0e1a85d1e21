# Interactive VIP for people (pygame).
#   python -m vip.play                                   # one 30-s solo trial, joystick or arrow keys
#   python -m vip.play mode=assisted assistant=pd        # arrows from an assistant
#   python -m vip.play +study=human_ai session=1 participant=P01   # the human-subject study
defaults:
  - physics: pyvip
  - assistant: none              # free play only; the study names its own assistants
  - crash_predictor: none        # gates the assistant's cues (assisted tasks): see conf/crash_predictor
  - tracking: local
  - _self_
  - override hydra/help: play           # python -m vip.play --help (conf/hydra/help/play.yaml)

# Free play (without +study): `n_trials` trials of `mode`, written to <out_dir>/<participant>/play/<mode>/.
mode: solo                     # solo | assisted | coaching
n_trials: 1
duration_s: 30.0
seed: 0

# The study (with +study=...): who and which session.
participant: P00
session: 1
survey: true                   # run the terminal survey after session 2
out_dir: outputs/human_ai      # the study's `out_dir` wins when it sets one

# Real-time loop
clock: real                    # real | fake (simulated time, for tests and simulated sessions)
fps: 60                        # rendered frames per second; physics always runs at 1/dt = 200 Hz
time_scale: 1.0                # pendulum seconds per clock second: 1 = real time; REF's pace ≈ 0.2175 (one 5-ms step per frame at ≈ 43.5 fps)
max_steps_per_frame: 40        # catch-up limit (0.2 s of physics); beyond it the lock slips (logged)
pause_on_crash: true           # "You have crashed. Press space to continue" (pause excluded from time)
prompts: true                  # "Press space to start" before each trial
headless: false                # true: SDL dummy video/audio drivers (no window)
catch: false                   # free play: random arrows (catch trial)
catch_prob: 0.5                # per frame, in a catch trial
coaching_execute: human_direction   # on disagreement: model's magnitude, person's direction (REF) | model
# The executed action outside coaching (vip.play.realtime): human — the person's input (actor 4
# while a cue shows, REF's rule); lagged | onset | ref — a simulated pilot (input.device=policy,
# vip.hitl_sim) flown as the engine flies its pilots: suggestions executed by that rule (vip.sim.trigger)
execute: human
# Its follow settings (under human: how a simulated person follows arrows, by the lagged rule),
# checked as trial.* is; null: the default of conf/trial/default.yaml
follow:
  acceptance_prob: null
  reaction_delay_s: null
  reaction_delay_jitter_s: null
  execution_noise: null
  ref_frame_rate_hz: null
  pilot_noise: null

display:
  mode: dots                   # dots | pendulum
  n_dots: 100
  coherence_pct: 50.0          # % of dots that rotate with θ each frame; the rest are redrawn
  size_px: 600
  dot_radius_px: 10
  field_radius_px: 230
  field_center_y_px: 330
  pendulum_length_px: 200
  show_time: true
  show_metadata: false         # θ and d on screen (demos)

input:
  device: joystick             # joystick (falls back to arrow keys without a stick) | keyboard | policy
  axis: 0
  dead_zone: 0.1               # |axis| below this is 0 (REF 0.1)
  pilot: null                  # device=policy: a pilot config (e.g. conf/pilot/*.yaml) plays the person
  cue_deflection: 0.5          # device=policy, execute=human: how far the person pushes when following an arrow

mlflow: false                  # true: one MLflow run per finished task in `tracking`'s store
tracking:
  experiment: ${oc.select:study.name,human_ai}   # the study's own experiment (human_ai; hitl_sim for make hitl-sim)
profile: quick                 # `assistant=` / `crash_predictor=gru` name trained models by this profile's alias

hydra:
  run:
    dir: outputs/play/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
  output_subdir: null
