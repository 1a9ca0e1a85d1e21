"""The whole two-session study without people (`python -m vip.hitl_sim`, `make hitl-sim`).

    python -m vip.hitl_sim [study=hitl_sim] [study.simulation.participants=4] [study.trial_duration_s=30]
                           [finetune.evaluate.n_trials=5 ...]   (conf/hitl_sim.yaml)

Each simulated participant flies both sessions through the code path a person uses; the
assistants they coach are fine-tuned in between; surveys and the study report follow. The study
itself is `vip.simulated_study`; this module is its command line.
"""
from __future__ import annotations

import sys

import hydra
from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

from vip.cli import fail, run_app
from vip.config import CONF_DIR, ConfigError, to_container


def compose(config_name: str, overrides: list[str]) -> dict:
    """conf/<config_name>.yaml with `overrides`, as a plain dict: what the command line would run
    (tests and benchmarks call `simulate_study(compose("hitl_sim", [...]))`)."""
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            return to_container(hydra_compose(config_name=config_name, overrides=overrides))
    finally:
        GlobalHydra.instance().clear()


def validate(cfg: DictConfig) -> tuple[list[str], list[str]]:
    if OmegaConf.select(cfg, "study.simulation") is None:
        raise ConfigError(f"study={cfg.study.name} has no study.simulation (who plays each participant): "
                          "expected a study to simulate, e.g. study=hitl_sim")
    # lazy: the study's library loads torch, pygame and the fine-tuning stack (~7 s), which --help
    # and a study without a simulation section do without
    from vip.simulated_study import study_plan

    return study_plan(to_container(cfg))


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="hitl_sim")
def _hydra_main(cfg: DictConfig) -> dict:
    # lazy: as in validate; vip.registry and vip.tracking load mlflow with it
    from vip.registry import ModelNotRegistered, RegistryUnavailable
    from vip.simulated_study import simulate_study
    from vip.tracking import StoreUnreachable

    try:
        return simulate_study(to_container(cfg))
    except (ValueError, ModelNotRegistered, RegistryUnavailable, StoreUnreachable) as e:
        fail("vip.hitl_sim", str(e))


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    # `+study=` is how vip.play adds a study; here it is in the defaults list already
    argv = [a.replace("+study=", "study=", 1) if a.startswith("+study=") else a for a in argv]
    run_app("vip.hitl_sim", CONF_DIR, "hitl_sim", _hydra_main, validate, argv, cells=None)


if __name__ == "__main__":
    main()
