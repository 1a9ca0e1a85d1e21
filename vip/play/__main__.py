"""`python -m vip.play [+study=human_ai session=1 participant=P01] [key=value ...]` (see conf/play.yaml)."""
from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from vip.config import CONF_DIR, ConfigError, to_container
from vip.play.app import play
from vip.play.realtime import SessionInterrupted


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="play")
def _main(cfg: DictConfig):
    # lazy: both load mlflow (~2.5 s); at module level `python -m vip.play --help` would wait for it
    from vip.registry import ModelNotRegistered, RegistryUnavailable
    from vip.tracking import StoreUnreachable

    try:
        return play(to_container(cfg))
    except SessionInterrupted:
        sys.exit(3)
    except (ConfigError, ValueError, ModelNotRegistered, RegistryUnavailable, StoreUnreachable) as e:
        print(f"vip.play: error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    _main()
