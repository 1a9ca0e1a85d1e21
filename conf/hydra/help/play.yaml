# `python -m vip.play --help` (selected in conf/play.yaml). No "$" in the text: Hydra fills
# $-names (string.Template) and would fail on any other.
app_name: vip.play
header: "vip.play: the interactive VIP for a person, free play or a session of the human-subject study"
footer: "The composed config: --cfg job. Hydra's own flags: --hydra-help."
template: |-
  ${hydra.help.header}

  Physics runs at 200 Hz locked to the real clock; trials are saved under
  out_dir/<participant>/. Keys: ← → (or the joystick) push the pendulum, space starts a trial
  or continues after a crash, Esc quits (a study session resumes where it stopped).

  Usage: python -m vip.play [+study=human_ai session=1|2 participant=P01] [group=option ...] [key=value ...]

  Config groups (group=option, conf/<group>/<option>.yaml):
    study            human_ai | hitl_sim (default: none, free play; add with +study=...)
    assistant        none (default) | pd | sac | ... (free play with mode=assisted or coaching)
    crash_predictor  none (default) | gru (gates the assistant's cues)
    physics          pyvip (default) | mars | mars_device
    tracking         local (default) | server: where mlflow=true logs each finished task

  Key overrides:
    display.mode=dots        what the person sees: dots (random-dot display) | pendulum;
                             in a study session its own: study.display.mode=pendulum
    input.device=joystick    joystick (arrow keys without a stick) | keyboard | policy
    mode=solo n_trials=1 duration_s=30    free play: solo | assisted | coaching
    time_scale=1.0           pendulum seconds per clock second (REF's pace: 0.2175)
    headless=true            no window (SDL dummy drivers)

  Examples:
    python -m vip.play display.mode=pendulum input.device=keyboard
    python -m vip.play +study=human_ai session=1 participant=P01

  ${hydra.help.footer}
