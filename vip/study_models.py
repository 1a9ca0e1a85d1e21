"""Which registered model a study assistant is, and its original and fine-tuned policy configs.

Shared by the human-subject protocol (vip.play) and fine-tuning (vip.finetuning), so it lives below both."""
from __future__ import annotations

from typing import Mapping

from vip.config import ConfigError
from vip.mlflow_names import Model

ALIAS = "hitl"  # the fine-tuned version's alias
ORIGINAL_ALIAS = "original"  # the version fine-tuning started from


def registered_name(entry: Mapping) -> str:
    """The registered model a study assistant lives under (PD: `vip-pd-<label>`)."""
    if entry.get("registered_name"):
        return str(entry["registered_name"])
    pol = entry["policy"]
    if pol.get("model"):
        # lazy: vip.registry loads mlflow (~2.5 s); vip.play imports this module, --help included
        from vip.registry import parse

        return parse(str(pol["model"]))[0]
    if entry.get("kind") == "pd":
        return Model.PD + str(entry.get("label", pol.get("name", "pd"))).lower().replace(" ", "-")
    raise ConfigError(f"study assistant {entry.get('label')!r} has no registered model: set registered_name")


def finetuned_policy_config(entry: Mapping, alias: str = ALIAS, command: str | None = None) -> dict:
    """The policy config of the assistant's fine-tuned version (alias `hitl`). `command`: what makes
    that version (`vip.finetune …`), named by the error when it is not registered yet."""
    if entry.get("finetuned_policy"):
        return dict(entry["finetuned_policy"])
    pol = dict(entry["policy"])
    uri = f"models:/{registered_name(entry)}@{alias}"
    if entry.get("kind") == "pd":
        return {"name": f"{pol.get('name', 'pd')}_{alias}", "_target_": "vip.policies.pd_registry.registered_pd", "model": uri,
                "sample_rate_hz": pol.get("sample_rate_hz", 50.0)}
    pol["model"] = uri
    pol["name"] = f"{pol.get('name', 'assistant')}_{alias}"
    if command:
        pol["train_command"] = command
    return pol


def original_policy_config(entry: Mapping) -> dict:
    """The assistant's original policy config. A bare registered name means "newest version",
    which after fine-tuning would be the `hitl` version; `finetune` therefore pins the version it
    started from with alias `original`, and a bare name resolves to that alias when it exists."""
    pol = dict(entry["policy"])
    uri = pol.get("model")
    if not uri:
        return pol
    from vip.registry import parse  # lazy: mlflow, as in registered_name

    name, alias, version = parse(str(uri))
    if alias is None and version is None:
        from mlflow.exceptions import MlflowException
        from mlflow.tracking import MlflowClient

        try:
            MlflowClient().get_model_version_by_alias(name, ORIGINAL_ALIAS)
            pol["model"] = f"models:/{name}@{ORIGINAL_ALIAS}"
        except MlflowException:
            pass
    return pol
