"""`python -m vip.play [+study=human_ai session=1 participant=P01] [key=value ...]` (see conf/play.yaml)."""
from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from vip.cli import run_app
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


def main(argv: list[str] | None = None) -> None:
    """The command line, composed before anything starts (vip.cli.run_app): a wrong key or option is
    one line and exit 2, as in the other commands."""
    run_app("vip.play", CONF_DIR, "play", _main, lambda cfg: cfg, argv, cells=None)


if __name__ == "__main__":
    main()
