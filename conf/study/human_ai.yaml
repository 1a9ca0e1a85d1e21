# The human-subject study of the paper (§5.2): 20 people, 2 sessions a week apart, a 50 %-coherent
# random-dot display. `python -m vip.play +study=human_ai session=1 participant=P01`.
# Between the sessions: `python -m vip.finetune +study=human_ai assistant=<key>` for every assistant.
name: human_ai
out_dir: outputs/human_ai
seed: 0
trials_per_task: 3
trial_duration_s: 30.0         # pendulum seconds; on the clock it lasts this / time_scale (conf/play.yaml)
catch_trials: false            # true: one random trial of each assisted task shows random arrows
catch_prob: 0.5                # per frame, in a catch trial
coaching_execute: human_direction
display:                       # overrides play.display
  mode: dots
  n_dots: 100
  coherence_pct: 50.0

# The five assistants of the paper's Table 2 (REF's name_mappings.json A–E). `kind` says how
# vip.finetune updates it: rl (BC of the actor), sac_airl (more AIRL rounds), dl (fine-tuning), pd.
# The fine-tuned version is the same registered model with alias `hitl`. Trained models are named
# by their training profile's alias (@quick here; the paper profile's models with e.g.
# study.assistants.A.policy.model=models:/vip-rl-sac@paper), which the `hitl` version never takes.
# (A bare name, the newest version, still works: vip.finetune then pins it with alias `original`.)
# Runs (play.mlflow=true, vip.finetune) go to the MLflow experiment named after the study.
# The paper gated the cues with the crash predictor: add `crash_predictor=gru` to the command
# (needs `python -m vip.train model=crash/gru`); without it cues follow the angle gate |θ| > 12°.
assistants:
  A:
    label: SAC
    kind: rl
    policy: {name: sac, _target_: vip.policies.rl.registered, model: "models:/vip-rl-sac@quick"}
  B:
    label: SAC-AIRL
    kind: sac_airl
    policy: {name: sac_airl, _target_: vip.policies.rl.registered, model: "models:/vip-rl-sac_airl@quick"}
  C:
    label: DDPG
    kind: rl
    policy: {name: ddpg, _target_: vip.policies.rl.registered, model: "models:/vip-rl-ddpg@quick"}
  D:
    label: MLP-GMB-0
    kind: dl
    policy: {name: mlp_gmb_0, _target_: vip.policies.dl.dl_policy, model: "models:/vip-dl-mlp-good_med_bad-w0-mars@quick"}
  E:
    label: LSTM-G-0.2
    kind: dl
    policy: {name: lstm_g_02, _target_: vip.policies.dl.dl_policy, model: "models:/vip-dl-lstm-good-w0.2-mars@quick"}

# Participant → assistants. Session 1 in groups of four per model (the paper); session 2 the next
# model in the cycle A→B→C→D→E→A, so nobody meets the same model twice (REF gave four people DDPG
# in both sessions).
assignment:
  P01: {session1: A, session2: B}
  P02: {session1: A, session2: B}
  P03: {session1: A, session2: B}
  P04: {session1: A, session2: B}
  P05: {session1: B, session2: C}
  P06: {session1: B, session2: C}
  P07: {session1: B, session2: C}
  P08: {session1: B, session2: C}
  P09: {session1: C, session2: D}
  P10: {session1: C, session2: D}
  P11: {session1: C, session2: D}
  P12: {session1: C, session2: D}
  P13: {session1: D, session2: E}
  P14: {session1: D, session2: E}
  P15: {session1: D, session2: E}
  P16: {session1: D, session2: E}
  P17: {session1: E, session2: A}
  P18: {session1: E, session2: A}
  P19: {session1: E, session2: A}
  P20: {session1: E, session2: A}

# Tasks per session (assistant: 1 = the participant's session-1 assistant, 2 = its session-2 one).
sessions:
  - - {task: solo, mode: solo}
    - {task: assisted, mode: assisted, assistant: 1}
    - {task: coaching, mode: coaching, assistant: 1}
  - - {task: solo, mode: solo}
    - {task: assisted_original, mode: assisted, assistant: 2}
    - {task: assisted_finetuned, mode: assisted, assistant: 2, version: hitl}
