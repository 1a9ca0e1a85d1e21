"""A pilot selection run again with the same inputs is skipped, as a training or a cell is.

Why: `make reproduce` runs every step each time and relies on each one skipping what is built;
the selection's flights are deterministic (seeded by trial index, vip.solo_flights), so the same
settings, zoo versions and data give the same twins, and flying them again costs minutes. The
selection's key (`selection_key`) hashes what it reads: its settings, the runtime, the data
files' fingerprints, the storage format and the registered zoo versions (and, without the
`select` stage, the MARS twins it continues from). Its run records the role versions it left
the twins' aliases on (`vip.twin.<group>_<source>` tags); the run is reused only while every
one of those aliases still points there, so a moved alias or a newer selection means flying again.
"""
from __future__ import annotations

import dataclasses
import shutil
import tempfile
from pathlib import Path

from mlflow.tracking import MlflowClient

from vip import registry, tracking
from vip.mlflow_names import Model
from vip.models import store
from vip.twins.choose import zoo_versions
from vip.twins.fidelity import GROUPS

KIND = "select_pilots"             # the selection run's `vip.kind`
ROLE_TAG = "vip.twin."             # + `<group>_<source>`: the role version its alias was left on
FEATURES_TABLE = "pilot_features.csv"  # beside the report (vip.twins.stages)


def selection_key(s) -> str:
    """The resume key of a selection with settings `s` (vip.twins.stages.Settings) on this store."""
    from vip.training.job import data_fingerprint  # lazy: the training package, as the stages import it

    settings = {f.name: getattr(s, f.name) for f in dataclasses.fields(s)
                if f.name not in ("jobs", "report", "tracking", "force", "train_sections")}
    data = s.train_sections.get("data") or {}
    inputs = {**settings, "physics": dataclasses.asdict(s.physics), "inference": dataclasses.asdict(s.inference),
              "data": data, "data_files": data_fingerprint(data), "model_format": store.FORMAT,
              "zoo": [f"{mv.name}/{mv.version}" for _, mv in zoo_versions("mars")]}
    if "select" not in s.stages:  # it reads the MARS twins an earlier selection registered
        inputs["mars_twins"] = {g: _role_version(g, "mars") for g in GROUPS}
    return tracking.resume_key(inputs)


def _role_version(group: str, source: str) -> str | None:
    try:
        mv = registry.resolve(Model.twin_uri(group, source))
    except registry.ModelNotRegistered:
        return None
    return f"{mv.name}/{mv.version}"


def roles_now() -> dict[str, str]:
    """{`vip.twin.<group>_<source>`: role version} of every twin role alias set now."""
    now = {f"{ROLE_TAG}{g}_{src}": _role_version(g, src) for src in ("mars", "vip") for g in GROUPS}
    return {k: v for k, v in now.items() if v is not None}


def reusable_run(experiment_id: str, key: str):
    """The newest FINISHED selection run with this key whose twin aliases are all where it left
    them, or None."""
    run = tracking.finished_run_with_key(experiment_id, key)  # the key hashes selection inputs only
    if run is None:
        return None
    left = {k: v for k, v in run.data.tags.items() if k.startswith(ROLE_TAG)}
    now = roles_now()
    return run if left and all(now.get(k) == v for k, v in left.items()) else None


def restore_reports(run, report: Path) -> None:
    """Put the run's report (logged under its file name) and features table where this selection
    would write them."""
    report.parent.mkdir(parents=True, exist_ok=True)
    client = MlflowClient()
    names = {a.path for a in client.list_artifacts(run.info.run_id)}
    with tempfile.TemporaryDirectory() as tmp:
        for name, path in ((report.name, report), (FEATURES_TABLE, report.with_name(FEATURES_TABLE))):
            if name in names:
                shutil.copyfile(client.download_artifacts(run.info.run_id, name, tmp), path)
