"""The names this project writes into MLflow, stated once: run tags, a cell's artifacts, the
registered models' name families, and the filter clause that finds runs by a tag. Every writer and
reader of a tag uses these, so a renamed tag cannot leave a reader behind (the report, the resume
check and the UI link all search by tag)."""
from __future__ import annotations


class Tag:
    """Run tags (prefix `vip.`); cells, training runs, sweeps, reports and study tasks carry them."""

    KIND = "vip.kind"                      # cell | train | sweep | report | select_pilots | finetune | human_task
    RESUME_KEY = "vip.resume_key"          # hash of a run's semantic config: a FINISHED run with it is not redone
    BASELINE_KEY = "vip.baseline_key"      # a cell's solo counterpart's key (assisted − solo differences)
    DIFFS_SOLO_RUN = "vip.diffs_solo_run"  # the solo run an assisted cell's differences were computed against
    SOLO_KEY = "vip.solo_key"              # a solo cell's key without the pilot-response rule (vip.cells.solo_key)
    SOLO_COPY_OF = "vip.solo_copy_of"      # a solo cell not simulated: the run (another rule's) whose numbers it took
    COPY_OF = "vip.copy_of"                # a cell not simulated: the run (another experiment's, same resume key) whose numbers it took
    PILOT = "vip.pilot"
    ASSISTANT = "vip.assistant"
    CRASH_PREDICTOR = "vip.crash_predictor"
    SEED = "vip.seed"
    N_TRIALS = "vip.n_trials"
    RULE = "vip.rule"                      # the pilot-response rule's label (vip.sensitivity.rule_label)
    PROFILE = "vip.profile"
    INFERENCE_RUNTIME = "vip.inference_runtime"  # torch | onnx: how the cell's networks were evaluated
    GIT_COMMIT = "vip.git_commit"
    SWEEP_ID = "vip.sweep_id"
    SWEEP_DIR = "vip.sweep_dir"
    CELL_GROUP = "vip.cell_group"
    ERROR = "vip.error"                    # why a run FAILED or was KILLED
    OWNER = "vip.owner"                    # host:pid of the process that writes a RUNNING run
    MODEL = "vip.model"
    REGISTERED_NAME = "vip.registered_name"
    TRAIN_COMMAND = "vip.train_command"
    SOLO_CHECK = "vip.solo_check"          # RL training runs and their versions: pass | fail
    SOURCE_EXPERIMENT = "vip.source_experiment"
    STUDY = "vip.study"
    PARTICIPANT = "vip.participant"
    SESSION = "vip.session"
    TASK = "vip.task"
    ASSISTANT_KIND = "vip.assistant_kind"
    ASSISTANT_VERSION = "vip.assistant_version"


class Artifact:
    """A cell run's artifacts (vip.run writes them; the differences and the report read them back)."""

    PER_TRIAL = "per_trial_metrics.csv"   # one row per trial: the metrics of vip.metrics.per_trial
    TRIAL_LOG = "trials.parquet"          # the per-step trial log (tracking.log_trials)
    PHASE_PLOT = "phase_plot.png"         # θ–ω of the first trial (tracking.log_plots)


class Model:
    """Registered model names by family (`models:/<name>@<alias>` in configs). The configs name the
    models a cell uses (conf/pilot, conf/assistant, conf/model/*/registered_name); these are the
    prefixes code builds or recognises names by."""

    DL = "vip-dl-"      # zoo networks: vip-dl-<arch>-<subset>-w<window>[f<future>]-<source> (vip.models.zoo)
    RL = "vip-rl-"      # RL and imitation assistants: vip-rl-<kind>, trained by model=rl/<kind>
    PD = "vip-pd-"      # a study's PD assistant with its gains in the version's tags (vip.finetuning)
    TWIN = "vip-twin-"  # twin roles: vip-twin-<group>-<source>, alias <group>_<source> (vip.select_pilots)

    @staticmethod
    def twin(group: str, source: str) -> str:
        """The role model of a twin group, `vip-twin-good-mars`."""
        return f"{Model.TWIN}{group}-{source}"

    @staticmethod
    def twin_uri(group: str, source: str) -> str:
        """The role's current version, `models:/vip-twin-good-mars@good_mars`."""
        return f"models:/{Model.twin(group, source)}@{group}_{source}"


def where(tag: str, value: str) -> str:
    """The search_runs filter clause `tags.`<tag>` = '<value>'`."""
    return f"tags.`{tag}` = '{value}'"
