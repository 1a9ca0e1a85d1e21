"""The joblib launcher's worker processes, started and warmed while a sweep's parent checks it.

Why: before Hydra launches a sweep, its parent composes and validates every cell and checks the
models it names (~10 s for the grid); only then does Hydra's joblib launcher start its loky
workers, and each imports mlflow, pandas and scipy (vip.cells) and, for a sweep of networks,
torch, SB3 and ONNX Runtime (~6 s in all) before its first cell. joblib reuses a
loky executor whose arguments are equal (joblib.executor.get_memmapping_executor), so a Parallel
call made early with the launcher's own arguments, built as the launcher builds them, starts the
very workers Hydra's call then uses, and their imports overlap the parent's checks.

Nothing a cell computes depends on it: the warm-up only imports modules, and each job sets its
own seeds and threads (vip.cells). A sweep whose first job names no registered model imports
only vip.cells, so analytic sweeps pay nothing for torch. The workers end with the command
(vip.cli.end_idle_workers), also when the checks fail.
"""
from __future__ import annotations

import importlib
import os
import threading
import warnings
from typing import Mapping, Sequence

JOBLIB_LAUNCHER = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"
CELL_MODULES = ("vip.cells",)  # what every job of vip.run imports
# what a job building networks imports: the torch, SB3 and ONNX Runtime paths of vip.policies. Not
# the exporter (onnx, torch.onnx: ~1.5 s of CPU per worker, while the parent's checks share the
# cores): a job imports it only where a graph is not in the export cache (vip.policies.onnx_cache)
NETWORK_MODULES = ("torch", "stable_baselines3", "onnxruntime", "vip.policies.rl",
                   "vip.policies.dl", "vip.policies.crash", "vip.policies.onnx_runtime")


def joblib_arguments(launcher: Mapping) -> dict | None:
    """The keyword arguments Hydra's joblib launcher passes to joblib.Parallel for this launcher
    config (hydra_joblib_launcher._core.launch); None for another launcher."""
    if launcher.get("_target_") != JOBLIB_LAUNCHER:
        return None
    from hydra_plugins.hydra_joblib_launcher._core import process_joblib_cfg  # lazy: only for a joblib sweep

    args = {k: v for k, v in launcher.items() if k != "_target_"}
    args["backend"] = "loky"
    process_joblib_cfg(args)
    return args


def _import(modules: Sequence[str]) -> int:
    for name in modules:
        importlib.import_module(name)
    return os.getpid()


class Warm:
    """One import task per worker, dispatched at once. `wait()` (once the sweep has run) collects
    the workers' pids; `cancel()` (nothing will run) ends the workers at once."""

    def __init__(self, arguments: dict, n_workers: int, modules: Sequence[str]):
        from joblib import Parallel, delayed  # lazy, as in joblib_arguments

        # a generator: joblib dispatches the tasks and returns at once (draining it must not be skipped:
        # closing it early would make joblib abort, and kill, the workers)
        self._results = Parallel(**arguments, return_as="generator_unordered")(
            delayed(_import)(tuple(modules)) for _ in range(n_workers))
        self.pids: list[int] = []

    def wait(self) -> list[int]:
        """The pids of the processes the tasks ran in; a warm-up that failed is left to the jobs,
        which import the same modules and report their own errors."""
        try:
            self.pids = sorted(self._results)
        except Exception:  # noqa: BLE001 — see the docstring
            pass
        return self.pids

    def cancel(self) -> None:
        """Close the tasks' generator: joblib aborts it and kills its workers (loky's terminate),
        quietly: its warning about cancelled tasks, and the KeyError its manager thread can raise
        when a task is withdrawn while that thread is queueing it (seen on a loaded machine),
        would follow the command's one-line error. The command is ending: nothing else runs in
        that executor."""
        quiet_manager_thread()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self._results.close()


LOKY_MANAGER_THREAD = "ExecutorManagerThread"  # the name loky's executor gives its manager thread


def quiet_manager_thread() -> None:
    """From now on, an exception ending loky's manager thread is not printed (other threads'
    still are, through the hook that was in place)."""
    previous = threading.excepthook
    if getattr(previous, "_vip_quiet_manager", False):
        return

    def hook(args):
        if args.thread is None or args.thread.name != LOKY_MANAGER_THREAD:
            previous(args)

    hook._vip_quiet_manager = True
    threading.excepthook = hook


def start(job_cfg) -> Warm | None:
    """Warm the launcher's workers for a sweep whose first job, composed with its `hydra` node, is
    `job_cfg`; None where there is nothing to warm (another launcher, a single worker)."""
    launcher = (job_cfg.get("hydra") or {}).get("launcher")
    arguments = joblib_arguments(launcher) if launcher is not None else None
    if arguments is None:
        return None
    from joblib import effective_n_jobs  # lazy, as in joblib_arguments

    n_workers = effective_n_jobs(arguments.get("n_jobs", 1))
    if n_workers < 2:
        return None
    names_a_model = any("models:/" in repr(job_cfg.get(k)) for k in job_cfg if k != "hydra")
    return Warm(arguments, n_workers, CELL_MODULES + (NETWORK_MODULES if names_a_model else ()))
