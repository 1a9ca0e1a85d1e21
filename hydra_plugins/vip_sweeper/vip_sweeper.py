"""vip's sweeper: Hydra's basic sweeper (the product of the sweep's values, in order) that can run
a sweep's last cell group as several jobs, and does not compose every job a second time.

Why split: a sweep of N equal cell groups on w workers ends with N mod w groups running while the
other workers idle (the sensitivity sweep's 11 rules on 2 workers: one core idle for a whole
group, ~45 s of its ~5 min). `split_last: k` deals the last job's `assistants` list to k jobs
in turn (`split_job`): the same cells, so every metric stays bit for bit the
same where the pilots' and the crash predictor's networks give each row the same bits in any
batch (the default runtimes: tests/test_onnx_runtime.py) — each assistant still sees exactly the
rows it saw. The layout is the config's, not the number of workers', so one worker or two give
the same numbers under any runtime. A last job that is not a cell group of ≥ k assistants is
left whole.

Why no second composition: vip's commands compose and validate every job and every cell of a
sweep before Hydra starts (vip.cli.preflight); the basic sweeper then composed each job again
(`validate_batch_is_legal`, ~0.3 s a job: 12 s for the DL zoo's 40) only to find errors the preflight has ruled
out. `validate: true` restores it.
"""
# no `from __future__ import annotations`: Hydra's plugin scan runs this module outside sys.modules,
# where a dataclass with string annotations cannot resolve them
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.config_store import ConfigStore

from vip.group_keys import GROUP_KEYS

ASSISTANTS = GROUP_KEYS["assistant"]


@dataclass
class VipSweeperConf:
    _target_: str = "hydra_plugins.vip_sweeper.vip_sweeper.VipSweeper"
    max_batch_size: Optional[int] = None
    params: Optional[Dict[str, str]] = None
    split_last: int = 1
    validate: bool = False


ConfigStore.instance().store(group="hydra/sweeper", name="vip", node=VipSweeperConf, provider="vip")


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def split_job(job: Sequence[str], assistants: Sequence[str], parts: int) -> List[List[str]]:
    """`job` as `parts` jobs, its `assistants` dealt to them in turn (part i gets entries i, i + parts,
    …, in order): a list grouped by kind (RL actors, then DL networks) gives each part a share of
    each kind, so the parts cost about the same. The job itself when it has fewer assistants than
    parts."""
    if parts <= 1 or len(assistants) < parts:
        return [list(job)]
    rest = [o for o in job if _key(o) != ASSISTANTS]
    return [[*rest, f"{ASSISTANTS}=[{','.join(assistants[i::parts])}]"] for i in range(parts)]


def check(sweeper) -> None:
    """ValueError (one line, naming the key) if a sweeper config of this class is invalid; vip's
    preflight calls it on a multirun's `hydra.sweeper` before anything runs."""
    if sweeper is None or sweeper.get("_target_") != VipSweeperConf._target_:
        return
    value = sweeper.get("split_last")
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"hydra.sweeper.split_last={value} is invalid: expected a whole number ≥ 1")


class VipSweeper(BasicSweeper):
    def __init__(self, max_batch_size: Optional[int] = None, params: Optional[Dict[str, str]] = None,
                 split_last: int = 1, validate: bool = False) -> None:
        super().__init__(max_batch_size=max_batch_size, params=params)
        check({"_target_": VipSweeperConf._target_, "split_last": split_last})
        self.split_last = split_last
        self.validate = bool(validate)

    def get_job_batch(self) -> Sequence[Sequence[str]]:
        batch = list(super().get_job_batch())
        if self.split_last > 1 and batch and self.is_done():  # the sweep's last batch
            batch[-1:] = split_job(batch[-1], self._assistants(batch[-1]), self.split_last)
        return batch

    def _assistants(self, job: Sequence[str]) -> List[str]:
        """The job's `assistants` list as composed (the experiment's, or the command line's)."""
        cfg = self.hydra_context.config_loader.load_sweep_config(master_config=self.config,
                                                                 sweep_overrides=list(job))
        value = cfg.get(ASSISTANTS)
        return [str(a) for a in value] if value is not None and not isinstance(value, str) else []

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        if self.validate:
            super().validate_batch_is_legal(batch)
