"""Registering a fine-tuned assistant: a new version of its registered model with alias `hitl`.

Before it is registered, the version the study's bare model name refers to gets alias
`original` (`pin_original`), so the session-2 task that flies the original still flies the same
version afterwards. PD assistants have no model of their own: their gains go to a
`vip-pd-<label>` version, in its tags too (vip.policies.pd_registry rebuilds it from them).
"""
from __future__ import annotations

from typing import Mapping

from mlflow.entities.model_registry import ModelVersion
from mlflow.tracking import MlflowClient

from vip import registry
from vip.study_models import ALIAS, ORIGINAL_ALIAS


def pin_original(entry: Mapping) -> None:
    """Give the version a bare registered name refers to now the alias `original`."""
    uri = entry["policy"].get("model")
    if not uri:
        return
    name, alias, version = registry.parse(str(uri))
    if alias is None and version is None:
        registry.set_alias(name, ORIGINAL_ALIAS, registry.resolve(str(uri)).version)


def register_pd(name: str, kp: float, kd: float) -> ModelVersion:
    """A PD assistant's refit gains as a new version of `name`, gains also in its tags."""
    mv = registry.log_pd(name, kp, kd)
    registry.describe_version(name, mv.version, {"kp": repr(kp), "kd": repr(kd)})
    return MlflowClient().get_model_version(name, str(mv.version))


def register_sb3(model, name: str, kind: str) -> ModelVersion:
    """A fine-tuned SB3 assistant (training kind `kind`) as a new version of `name`."""
    return registry.log_sb3(model, {"algo": kind, "registered_name": name}, ALIAS)


def register_torch(module, name: str) -> ModelVersion:
    """A fine-tuned torch regressor as a new version of `name`."""
    return registry.log_torch(module, name)


def mark_finetuned(name: str, version: str, finetuned_from: str, samples: int) -> None:
    """Point alias `hitl` at the new version and tag what it was fine-tuned from and on how many samples."""
    registry.set_alias(name, ALIAS, version)
    client = MlflowClient()
    client.set_model_version_tag(name, str(version), "finetuned_from", finetuned_from)
    client.set_model_version_tag(name, str(version), "hitl_samples", str(samples))
