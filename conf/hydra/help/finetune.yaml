# `python -m vip.finetune --help` (selected in conf/finetune.yaml). No "$" in the text: Hydra
# fills $-names (string.Template).
app_name: vip.finetune
header: "vip.finetune: fine-tune a study assistant on its session-1 coaching disagreements"
footer: "The composed config: --cfg job. Hydra's own flags: --hydra-help."
template: |-
  ${hydra.help.header}

  Reads every finished session-1 coaching trial of the assistant in data=..., refits it (rl:
  behaviour cloning of the actor; sac_airl: more AIRL rounds; dl: supervised fine-tuning; pd:
  ridge refit of the gains), registers the result with alias hitl and logs the fit and the solo
  performance before and after to one MLflow run.

  Usage: python -m vip.finetune assistant=A data=outputs/human_ai [study=human_ai] [target=human]

  Config groups (group=option, conf/<group>/<option>.yaml):
    study       human_ai (default) | hitl_sim
    physics     pyvip (default) | mars | mars_device
    tracking    local (default) | server (VIP_TRACKING_URI)
    finetuning  default (the target, the fit's budget per kind, the solo flights; keys at the top level)

  Key overrides:
    assistant=A           a key of study.assistants (required; the config's assistant_key)
    data=outputs/human_ai the study's output folder (default: study.out_dir; the config's data_dir)
    target=model_flipped  model_flipped: −model action (REF) | human: the person's input
    bc.epochs=20 dl.learning_rate=1e-4   the fit's budget per kind (bc, airl, dl, pd)
    evaluate.n_trials=5   the solo flights before and after

  Examples:
    python -m vip.finetune assistant=A data=outputs/human_ai

  ${hydra.help.footer}
