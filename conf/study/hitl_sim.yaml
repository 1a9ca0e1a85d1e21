# The human-subject study without people (`python -m vip.hitl_sim`, `make hitl-sim`): a synthetic
# person (vip.data.synthetic) plays each participant in every task of both sessions, on a
# simulated clock with the headless display; between the sessions vip.finetune fine-tunes each
# assistant on the session-1 coaching data, and the study report runs at the end.
name: hitl_sim
out_dir: outputs/hitl_sim
seed: 0
trials_per_task: 3
trial_duration_s: 30.0         # pendulum seconds; on the clock it lasts this / time_scale (conf/play.yaml)
catch_trials: true
catch_prob: 0.5
coaching_execute: human_direction
display:
  mode: dots
  n_dots: 100
  coherence_pct: 50.0

# Two analytic assistants (no training needed); any entry of conf/study/human_ai.yaml works here
# once its model is registered.
assistants:
  A:
    label: PD-soft
    kind: pd
    policy: {name: pd_soft, _target_: vip.policies.analytic.PDAssistant, kp: 0.3, kd: 0.12, sample_rate_hz: 50.0}
  B:
    label: PD-firm
    kind: pd
    policy: {name: pd_firm, _target_: vip.policies.analytic.PDAssistant, kp: 0.5, kd: 0.2, sample_rate_hz: 50.0}

assignment:
  P01: {session1: A, session2: B}
  P02: {session1: B, session2: A}
  P03: {session1: A, session2: B}
  P04: {session1: B, session2: A}

sessions:
  - - {task: solo, mode: solo}
    - {task: assisted, mode: assisted, assistant: 1}
    - {task: coaching, mode: coaching, assistant: 1}
  - - {task: solo, mode: solo}
    - {task: assisted_original, mode: assisted, assistant: 2}
    - {task: assisted_finetuned, mode: assisted, assistant: 2, version: hitl}

simulation:
  participants: 4              # the first n of `assignment`
  people:                      # who plays each participant (a pilot config; cycles if fewer)
    - {_target_: vip.data.synthetic.human_pilot, group: good, person: 0, name: human_good}
    - {_target_: vip.data.synthetic.human_pilot, group: medium, person: 0, name: human_medium}
    - {_target_: vip.data.synthetic.human_pilot, group: bad, person: 0, name: human_bad}
    - {_target_: vip.data.synthetic.human_pilot, group: medium, person: 1, name: human_medium}
  # how they follow arrows: conf/play.yaml's `execute`, `follow` and input.cue_deflection (vip.play.input.PolicyInput)
  fps: 20                      # rendered frames per simulated second (headless)
  render: true                 # draw every frame with the SDL dummy driver (false: no display at all)
  clock_overshoot_s: 0.01      # each simulated frame sleep overshoots by U(0, this): slow frames
  prompt_delay_s: 0.3          # a "Press space" prompt is answered this long (simulated s) after it shows
  fresh: true                  # delete out_dir first
