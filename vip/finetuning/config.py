"""What a fine-tune config may choose, checked before anything runs: the assistant (a key of
the study's), its kind (one there is a fit for, vip.finetuning.fits) and the target rule.

Kept free of torch and MLflow, so that `python -m vip.finetune` reports a wrong command line in
about a second instead of after importing both (several seconds).
"""
from __future__ import annotations

from typing import Mapping

from vip.config import ConfigError

KINDS = ("pd", "rl", "sac_airl", "dl")     # study.assistants.<key>.kind (conf/study/*.yaml)
TARGETS = ("model_flipped", "human")       # `target`: −model_action (REF's study notebook) | the person's input


def check_target(rule: str) -> None:
    if rule not in TARGETS:
        raise ConfigError(f"target={rule!r} is invalid: expected model_flipped or human")


def check(cfg: Mapping) -> tuple[str, dict, str]:
    """(key, study entry, kind) of the assistant to fine-tune; a ConfigError (one line) for an
    assistant the study does not have, a kind there is no fit for, or an unknown target."""
    assistants = cfg["study"]["assistants"]
    key = str(cfg["assistant_key"])
    if key not in assistants:
        raise ConfigError(f"assistant={key!r} is not in study.assistants: expected one of {', '.join(assistants)}")
    entry = assistants[key]
    kind = entry.get("kind")
    if kind not in KINDS:
        raise ConfigError(f"study.assistants.{key}.kind={kind!r} is invalid: expected one of {', '.join(KINDS)}")
    check_target(str(cfg["target"]))
    return key, entry, kind
