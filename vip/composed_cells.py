"""The cell configs a sweep's preflight composed, handed to its jobs so they are not composed twice.

Why: composing one cell's config with Hydra costs ~0.14 s, and a cell group's job composes each
of its cells again after the preflight (`vip.cli.preflight`) composed and validated every cell of
the sweep: 9 s per job of the grid (66 cells), 7.5 s per job of the sensitivity sweep (54), twice
per cell in all. The preflight keeps each cell's resolved config (`keep`), `publish` writes them to
one JSON file in a temporary folder named by `ENV` (inherited by the launcher's worker processes)
and a job looks its cells up (`lookup`) by their overrides. A cell it does not find (another
spelling of an override, a launcher whose workers cannot see the file) is composed as before, so
the numbers never depend on the handoff: the config is the one Hydra composes from the same
overrides (assembled from its options' parts only where that is exact, vip.compose_by_parts),
seconds earlier.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from functools import cache
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

ENV = "VIP_COMPOSED_CELLS"  # path of the JSON file {key: resolved cell config}
_kept: dict[str, dict] = {}
_folder: list[str] = []  # the folder `publish` made, for `discard`


def key(overrides: list[str]) -> str | None:
    """One cell's overrides as a key, whatever their order; None when a key is overridden twice
    (then the order matters, and the cell is composed in its job). Hydra's own overrides
    (`hydra.sweep.dir=...`, `hydra/launcher=...`) are left out: a job sees them apart from its
    task overrides, and they only shape the `hydra` node, which a kept config does not hold."""
    mine = [o for o in overrides if not o.lstrip("+~").startswith(("hydra.", "hydra/"))]
    names = [o.split("=", 1)[0].lstrip("+~") for o in mine]
    if len(set(names)) < len(names):
        return None
    return json.dumps(sorted(mine))


def keep(overrides: list[str], cfg: DictConfig | dict) -> None:
    """Preflight: remember a composed cell's config (resolved, without the hydra node)."""
    from vip.config import to_container  # lazy: vip.config loads the engine; this module is also read by jobs

    k = key(overrides)
    if k is not None:
        _kept[k] = to_container(cfg)


def reserve() -> str:
    """Name the file in `ENV` now and write it at `publish`: a worker process inherits the
    environment when it starts, so workers started before the preflight ends (vip.warm_workers)
    would not see a name set later, and would compose their cells again. Returns the folder,
    which `discard` removes with whatever else the sweep's parent put in it."""
    if not _folder:
        folder = tempfile.mkdtemp(prefix="vip-cells-")
        os.environ[ENV] = str(Path(folder) / "cells.json")
        _folder.append(folder)
    return _folder[0]


def publish() -> str | None:
    """Write the kept cells for the jobs; returns the folder `discard` removes (None: none kept)."""
    if not _kept:
        return None
    reserve()
    Path(os.environ[ENV]).write_text(json.dumps(_kept))
    return _folder[0]


def discard() -> None:
    """After the sweep: the file is the preflight's, not a record; nothing of it is left."""
    for folder in _folder:
        shutil.rmtree(folder, ignore_errors=True)
        if os.environ.get(ENV, "").startswith(folder):
            del os.environ[ENV]
    _folder.clear()
    _kept.clear()
    _published.cache_clear()


@cache
def _published(path: str) -> dict[str, dict]:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):  # not visible from this worker (another machine): compose instead
        return {}


def lookup(overrides: list[str]) -> DictConfig | None:
    """In a job: the preflight's config of the cell with these overrides, or None."""
    path, k = os.environ.get(ENV), key(overrides)
    if not path or k is None:
        return None
    found = _published(path).get(k)
    if found is None:
        return None
    cfg = OmegaConf.create(found)
    OmegaConf.set_struct(cfg, True)  # as Hydra's compose returns it: a typo'd key is an error
    return cfg
