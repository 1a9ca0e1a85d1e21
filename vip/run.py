"""Run cells of the co-performance study: `python -m vip.run [-m] group=option key=value ...`.

One cell = pilot × assistant × crash predictor × trial parameters → B trials simulated in
lockstep → per-trial and per-cell metrics → one MLflow run (nested under the sweep's parent run
in multirun mode). Every config is composed and validated before anything runs, so a typo or an
out-of-range value costs one line and a non-zero exit, never a half-finished sweep.

Cell groups (`pilots=[...]`, `assistants=[...]`, `responses=[...]`: several cells in one engine
call, logged as the runs the cells give as one job each) are described in vip.cells:
    python -m vip.run -m pilot=pd,human_good 'assistants=[none,pd]'     # 2 jobs, 4 cell runs
    python -m vip.run 'pilots=[pd,human_good]' 'assistants=[none,pd]'   # 1 job, the same 4 runs
"""
from __future__ import annotations

import os
from functools import cache

import hydra
from omegaconf import DictConfig

from vip import composed_cells
from vip.cli import run_app
from vip.config import CONF_DIR


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def _hydra_main(cfg: DictConfig):
    from vip.cells import run_cell  # lazy (start-up time): `--help` loads neither mlflow nor pandas

    return run_cell(cfg)


@cache
def _models():
    from vip.cells import ModelCheck  # lazy (start-up time), as in _hydra_main

    return ModelCheck()


def main(argv: list[str] | None = None) -> None:
    def after_preflight() -> None:
        _models().check()
        composed_cells.publish()  # the jobs' cells, as the preflight composed them

    def warm(cfg):
        from vip import tracking, warm_workers  # lazy: joblib and the launcher's module load only for a sweep

        # before the workers start, which inherit the environment then: the names of the files the
        # parent writes later, the cells' configs and the sweep's ids
        tracking.reserve_sweep_file(composed_cells.reserve())
        return warm_workers.start(cfg)

    def after_run() -> None:
        from vip import tracking  # lazy, as in warm

        composed_cells.discard()
        os.environ.pop(tracking.SWEEP_FILE_ENV, None)

    run_app("vip.run", CONF_DIR, "config", _hydra_main, lambda cfg: _models()(cfg), argv,
            after_preflight=after_preflight, keep=composed_cells.keep, after_run=after_run, warm=warm)


if __name__ == "__main__":
    main()
