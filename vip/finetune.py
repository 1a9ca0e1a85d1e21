"""Fine-tune a study assistant on its session-1 coaching disagreements (paper §5.2):

    python -m vip.finetune assistant=A data=outputs/human_ai [study=...] [target=human]

Reads every finished coaching trial of assistant A (a key of `study.assistants`) under `data`,
refits it by its kind, registers the result with alias `hitl` and logs the fit and the solo
flights before and after to one MLflow run (how: vip.finetuning; settings: conf/finetune.yaml
and conf/finetuning/default.yaml).
"""
from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig, OmegaConf

from vip.cli import fail, run_app
from vip.config import CONF_DIR, ConfigError, to_container
from vip.finetuning.config import check
from vip.registry import ModelNotRegistered, RegistryUnavailable
from vip.tracking import StoreUnreachable

# This command's own spellings. `assistant` and `data` are also config groups of conf/ (a cell's
# assistant, the training data), so Hydra would read `assistant=A` as choosing conf/assistant/A.yaml;
# `+study=` is how vip.play adds a study (here it is in the defaults list already).
SPELLINGS = {"assistant=": "assistant_key=", "data=": "data_dir=", "+study=": "study="}


def hydra_overrides(argv: list[str]) -> list[str]:
    """The command line with this command's spellings as the keys of conf/finetune.yaml."""
    return [next((key + a[len(spelling):] for spelling, key in SPELLINGS.items() if a.startswith(spelling)), a)
            for a in argv]


def validate(cfg: DictConfig) -> dict:
    """Before anything runs: the assistant is one of the study's, of a kind there is a fit for."""
    if OmegaConf.is_missing(cfg, "assistant_key"):
        raise ConfigError(f"assistant is required: expected assistant=<one of {', '.join(cfg.study.assistants)}>")
    c = to_container(cfg)
    check(c)
    return c


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="finetune")
def _hydra_main(cfg: DictConfig) -> dict:
    # imported here for start-up time: the fits need torch, SB3 and imitation, 3-4 s of imports
    # that `--help` and a wrong command line (checked by vip.finetuning.config) do without
    from vip.finetuning.assistant import finetune

    try:
        return finetune(to_container(cfg))
    except (ValueError, ModelNotRegistered, RegistryUnavailable, StoreUnreachable) as e:
        fail("vip.finetune", str(e))


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    run_app("vip.finetune", CONF_DIR, "finetune", _hydra_main, validate, hydra_overrides(argv), cells=None)


if __name__ == "__main__":
    main()
