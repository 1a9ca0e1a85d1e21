# `python -m vip.run --help` (selected in conf/config.yaml). No "$" in the text: Hydra fills
# $-names (string.Template) and would fail on any other.
app_name: vip.run
header: "vip.run: simulate cells of the digital-twins study and log each to MLflow"
footer: "The composed config: --cfg job. Hydra's own flags: --hydra-help."
template: |-
  ${hydra.help.header}

  A cell is pilot × assistant × crash predictor × trial parameters: its trials are simulated in
  lockstep and logged as one MLflow run <pilot>/<assistant> (in the experiment of the sweep:
  digital_twins, digital_twins_sensitivity, smoke; else vip). Every job of a command line is
  composed and validated before anything runs; a cell already FINISHED with the same config is
  skipped (force=true runs it again).

  Usage: python -m vip.run [-m] [group=option ...] [key=value ...]    (-m: a sweep, a,b,c per key)

  Config groups (group=option, conf/<group>/<option>.yaml):
    pilot            pd (default) | good_mars med_mars bad_mars good_vip med_vip bad_vip (twins)
                     | human_good human_med human_bad (synthetic people)
    assistant        none (default: solo) | pd | sac sac_airl sac_bc ddpg ddpg_bc | external
                     | the DL zoo: mlp_g_0.2, lstm_gmb_0.2, gru_g_0.3f0.1, ... (conf/assistant/)
    crash_predictor  none (default) | gru (gates the assistant's cues)
    physics          pyvip (default) | mars | mars_device
    trial            default (trial.* keys below)
    response         pilot-response rule presets: immediate, lagged_0.1|0.2|0.4, onset_0.1|0.2|0.4,
                     ref_20, ref_60, accept_0.5, accept_1.0 (default: none, trial.* as given)
    tracking         local (default: sqlite outputs/mlflow.db) | server (VIP_TRACKING_URI)
    inference        default: how the networks run (inference.runtime=auto | torch | onnx)
    experiment       a sweep: smoke, digital_twins, digital_twins_full, digital_twins_sensitivity
    hydra/launcher   joblib2 (default: 2 workers) | local | slurm

  Key overrides:
    trial.n_trials=3 trial.duration_s=30   trials per cell and their length in seconds
    trial.seed=0                           trial i of every cell of a seed shares its noise draws
    trial.follow=ref                       how the pilot takes a cue: ref | lagged | onset, with
                                           trial.reaction_delay_s, trial.acceptance_prob
    'pilots=[a,b]' 'assistants=[c,d]'      a cell group: every pilot × assistant in one engine call
    'responses=[lagged_0.4,ref_20]'        … × every listed pilot-response rule (conf/response/)
    profile=quick                          the trained models' alias: models:/<name>@quick | @paper
    inference.runtime=auto                 how the networks run: auto | torch | onnx (conf/inference/default.yaml)
    trial.assistant_evaluate=usable        where a pure assistant runs: usable | gated | always
    force=true                             rerun cells already FINISHED with the same config
    hydra.launcher.n_jobs=2                worker processes of a sweep

  Examples:
    python -m vip.run pilot=pd assistant=pd
    python -m vip.run -m experiment=digital_twins trial.n_trials=10

  ${hydra.help.footer}
