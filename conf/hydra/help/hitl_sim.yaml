# `python -m vip.hitl_sim --help` (selected in conf/hitl_sim.yaml). No "$" in the text: Hydra
# fills $-names (string.Template).
app_name: vip.hitl_sim
header: "vip.hitl_sim: the whole two-session human-subject study with synthetic people, headless"
footer: "Any key of conf/play.yaml: key=value; of conf/finetuning/default.yaml: finetune.key=value. The composed config: --cfg job."
template: |-
  ${hydra.help.header}

  Each simulated participant's synthetic person holds the joystick through the same code a
  person uses (real-time loop on a simulated clock, headless display, pygame events): everyone's
  session 1, vip.finetune for every coached assistant, everyone's session 2, a survey answered
  from the person's own results, then the study report (study.out_dir/report/).

  Usage: python -m vip.hitl_sim [study=hitl_sim] [key=value ...]

  Config groups (group=option, conf/<group>/<option>.yaml):
    study      hitl_sim (default: two PD assistants, no training needed; a study needs a
               study.simulation section, who plays each participant)
    physics    pyvip (default) | mars | mars_device
    tracking   local (default) | server (VIP_TRACKING_URI)

  Key overrides:
    study.simulation.participants=4   how many synthetic participants
    study.trial_duration_s=30 study.trials_per_task=3   the length of each session
    study.out_dir=outputs/hitl_sim    where trials and the report go
    execute=ref                       how the synthetic people follow arrows (conf/play.yaml)
    finetune.evaluate.n_trials=5      the fine-tuning's settings (conf/finetuning/default.yaml)

  Examples:
    python -m vip.hitl_sim study.simulation.participants=2 study.trial_duration_s=5

  ${hydra.help.footer}
