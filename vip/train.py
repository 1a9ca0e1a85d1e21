"""Train one model and register it: `python -m vip.train model=<kind>/<name> [profile=...]`.

Each model config names its `trainer` (a callable `trainer(cfg) -> dict`), which runs inside an
active MLflow run opened here, logs its curves and metrics, logs the model and registers it, with
the alias `<profile>` on the new version (configs name models as `models:/<name>@<profile>`).
Training runs go to the MLflow experiment `training` (conf/train.yaml), each named by the model
it registers (`vip-dl-lstm-good-w0.2-mars`, `vip-rl-sac`, `vip-crash-gru`; ` seed=<n>` for a
seed other than 0).
"""
from __future__ import annotations

import hydra
from omegaconf import DictConfig

from vip.cli import run_app
from vip.config import CONF_DIR


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train")
def _hydra_main(cfg: DictConfig):
    from vip.training.job import train  # lazy (start-up time): `--help` loads neither mlflow nor torch

    return train(cfg)


def _validate(cfg):
    from vip.training.job import validate_train  # lazy (start-up time), as in _hydra_main

    return validate_train(cfg)


def main(argv: list[str] | None = None) -> None:
    run_app("vip.train", CONF_DIR, "train", _hydra_main, _validate, argv)


if __name__ == "__main__":
    main()
