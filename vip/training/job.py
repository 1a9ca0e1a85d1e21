"""One training job, the part every trainer shares: validate the config, skip what a FINISHED run
with the same resume key already trained, open the MLflow run (experiment `training`, named by
the model it registers), call the model's `trainer(cfg) -> dict` inside it, and record a failure.
`vip.train` runs it for a command line; `vip.twins` for each model the pilot selection trains.
"""
from __future__ import annotations

import sys
from pathlib import Path

from omegaconf import DictConfig

from vip import tracking
from vip.cli import fail
from vip.config import ConfigError, resolve_target, to_container
from vip.data.frame_cache import file_stamp
from vip.mlflow_names import Tag
from vip.models import store
from vip.registry import ModelNotRegistered, alias_run_versions

PROFILES = ("quick", "paper")
# Where training runs went before they had an experiment of their own: a store written then
# still counts them as trained (their resume keys are looked up there too).
LEGACY_EXPERIMENT = "vip"


def validate_train(cfg: DictConfig):
    """Common checks; the trainer validates its own model section."""
    c = to_container(cfg)
    model = c.get("model")
    if not isinstance(model, dict) or "trainer" not in model or "name" not in model:
        raise ConfigError("model: expected a model config with 'name' and 'trainer' (e.g. model=rl/sac)")
    if c.get("profile") not in PROFILES:
        raise ConfigError(f"profile={c.get('profile')!r} is invalid: expected one of {', '.join(PROFILES)}")
    trainer = resolve_target(model["trainer"], "model.trainer")
    check = getattr(sys.modules[trainer.__module__], "validate", None)
    if callable(check):
        check(cfg)
    return c


def data_fingerprint(data: dict) -> dict:
    """(size, mtime) of every data file the config names: regenerated data means retraining."""
    out = {}
    for source, section in data.items():
        for key, value in (section.items() if isinstance(section, dict) else []):
            if key.endswith("path") and value and Path(str(value)).is_file():
                out[f"{source}.{key}"] = file_stamp(value)
    return out


def registered_name(c: dict, trainer) -> str:
    """The registry name the run's model gets: the trainer module's `registered_name_for(config)`
    (the DL zoo derives it from architecture, data and window), else `model.registered_name`."""
    derive = getattr(sys.modules[trainer.__module__], "registered_name_for", None)
    return str(derive(c) if callable(derive) else c["model"].get("registered_name") or c["model"]["name"])


def lookup_experiments(exp_id: str) -> list[str]:
    """The experiment ids a resume key is looked up in: the run's own and `LEGACY_EXPERIMENT`."""
    from mlflow.tracking import MlflowClient

    legacy = MlflowClient().get_experiment_by_name(LEGACY_EXPERIMENT)
    return [exp_id] + ([legacy.experiment_id] if legacy is not None and legacy.experiment_id != exp_id else [])


def train(cfg: DictConfig) -> dict:
    import mlflow

    c = validate_train(cfg)
    exp_id = tracking.prepare_store(c["tracking"])
    parent = tracking.sweep_ids()[0]
    trainer = resolve_target(c["model"]["trainer"], "model.trainer")
    # the storage format too: a model stored in an older format (pickled) is retrained, not skipped
    key = tracking.resume_key({**{k: c.get(k) for k in ("model", "data", "physics", "profile", "seed")},
                               "data_files": data_fingerprint(c.get("data") or {}), "model_format": store.FORMAT})
    name = c["model"]["name"]
    registered = registered_name(c, trainer)
    seed = int(c["seed"])
    if not c["force"]:
        done = tracking.finished_run_with_key(lookup_experiments(exp_id), key)
        if done is not None:
            # a version registered before the DL trainer set the profile's alias gets it now
            alias_run_versions(done.info.run_id, c["profile"])
            print(f"[vip] train/{name}: already trained with this config (run {done.info.run_id}); "
                  "skipped (force=true retrains)")
            return {"skipped": done.info.run_id}
    mlflow.end_run()
    with mlflow.start_run(experiment_id=exp_id, run_name=registered + (f" seed={seed}" if seed else ""),
                          parent_run_id=parent, nested=parent is not None,
                          tags={Tag.KIND: "train", Tag.MODEL: name, Tag.REGISTERED_NAME: registered,
                                Tag.SEED: str(seed), Tag.RESUME_KEY: key,
                                Tag.PROFILE: c["profile"], Tag.GIT_COMMIT: tracking.git_commit(),
                                Tag.OWNER: tracking.owner()}) as run:
        mlflow.log_params(tracking.flatten(c))
        try:
            result = trainer(cfg) or {}
        except Exception as e:
            mlflow.set_tag(Tag.ERROR, f"{type(e).__name__}: {e}"[:5000])
            mlflow.end_run("FAILED")
            if parent is None:
                if isinstance(e, ModelNotRegistered):  # a missing or pickled model.init_from: one line
                    fail("vip.train", str(e))
                raise
            print(f"[vip] train/{c['model']['name']}: FAILED: {e}", file=sys.stderr)
            return {"failed": str(e)}
        print(f"[vip] train/{c['model']['name']}: done (run {run.info.run_id}) {result}")
        return result
