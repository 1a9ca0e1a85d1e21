"""A fine-tuned PD assistant from the registry: its gains are the tags `kp` and `kd` of a
`vip-pd-<label>` version (written by vip.finetuning.registration), so a study session flies the
version an alias (`@hitl`) names, as it flies a registered network."""
from __future__ import annotations

from mlflow.tracking import MlflowClient

from vip.policies.analytic import PDAssistant
from vip.registry import resolve

FINETUNE_COMMAND = "python -m vip.finetune assistant=<key> data=<coaching runs dir>"


def registered_pd(model: str, name: str = "pd_hitl", sample_rate_hz: float = 50.0) -> PDAssistant:
    """Builder: a PD assistant whose gains are the tags of a registered `vip-pd-*` version."""
    mv = resolve(model, FINETUNE_COMMAND)
    tags = MlflowClient().get_model_version(mv.name, mv.version).tags
    return PDAssistant(kp=float(tags["kp"]), kd=float(tags["kd"]), sample_rate_hz=sample_rate_hz, name=name)
