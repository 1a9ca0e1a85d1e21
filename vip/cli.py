"""Command-line front door shared by the Hydra apps: compose and validate before running.

Hydra reports a bad override with a multi-line message and a stack-trace hint, and a value out of
range would only surface inside a job. `preflight` composes the config of every combination a
sweep will run (command-line sweeps and `hydra.sweeper.params`) and validates each, turning the
first problem into one line and exit code 2 — before a store, run or output folder is touched.
A job that stands for several cells (vip.run's `pilots` / `assistants` lists) is expanded into
its cells, each composed (from its options' parts where that is exact: vip.compose_by_parts) and
validated; a cell that does not compose is reported with its label.
"""
from __future__ import annotations

import itertools
import multiprocessing
import os
import re
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from hydra_plugins.vip_sweeper import vip_sweeper
from vip import compose_by_parts
from vip.config import ConfigError, group_cells

HYDRA_FLAGS_WITH_VALUE = {"--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd",
                          "--experimental-rerun", "--info", "-i", "--cfg", "-c", "--package", "-p"}
MAX_COMBINATIONS = 2000


def fail(prog: str, message: str) -> None:
    print(f"{prog}: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def exit_on_failed_jobs(prog: str) -> None:
    """After a multirun: exit 1 with a summary line if any job's run ended FAILED."""
    from vip.tracking import LAST_SWEEP  # lazy: mlflow, as in run_app

    counts = LAST_SWEEP.get("counts", {})
    failed = counts.get("FAILED", 0)
    if failed:
        total = sum(counts.values())
        print(f"{prog}: {failed} of {total} jobs FAILED (parent run {LAST_SWEEP['parent_run_id']}); "
              "their errors are in the runs' 'vip.error' tags", file=sys.stderr)
        raise SystemExit(1)


CellsOf = Callable[[object, list[str]], Sequence[tuple[str, list[str]]] | None]


HELP_FLAGS = ("--help", "-h")
# Hydra's modes, each flag with its long name: it runs one of them, and two are its ValueError
# with a traceback, so the command line is checked first
MODE_FLAGS = {"--run": "--run", "-r": "--run", "--multirun": "--multirun", "-m": "--multirun",
              "--cfg": "--cfg", "-c": "--cfg", "--info": "--info", "-i": "--info",
              "--shell-completion": "--shell-completion", "-sc": "--shell-completion"}
HYDRA_FOOTER = ("Any key: key=value (a sweep: -m key=a,b). The composed config: --cfg job. "
                "Hydra's own flags: --hydra-help.")


def _options(conf_dir: str, group: str) -> list[str]:
    root = Path(conf_dir) / group
    return sorted(str(p.relative_to(root).with_suffix("")) for p in root.rglob("*.yaml"))


def help_template(conf_dir: str, config_name: str, name: str | None = None) -> str | None:
    """The text of conf/hydra/help/<name>.yaml (default: the option the primary config selects
    with `override hydra/help: <name>`), rendered as Hydra renders it; None without one. Lets a
    command print the same help when Hydra cannot compose its config, or never runs Hydra."""
    import string

    import yaml

    if name is None:
        primary = yaml.safe_load((Path(conf_dir) / f"{config_name}.yaml").read_text()) or {}
        name = next((str(v) for e in primary.get("defaults", []) if isinstance(e, dict)
                     for k, v in e.items() if k.replace(" ", "") == "overridehydra/help"), None)
    path = Path(conf_dir) / "hydra" / "help" / f"{name}.yaml"
    if name is None or not path.exists():
        return None
    text = OmegaConf.create({"hydra": {"help": OmegaConf.load(path)}}).hydra.help.template
    return string.Template(text).safe_substitute(APP_CONFIG_GROUPS="", HYDRA_CONFIG_GROUPS="", CONFIG="",
                                                 FLAGS_HELP="")


def app_help(doc: str, conf_dir: str, config_name: str, footer: str = HYDRA_FOOTER,
             extra: dict[str, str | None] | None = None, help_name: str | None = None) -> str:
    """`--help` of a config-driven command: its hydra/help template (`help_template`) or, without
    one, its docstring and every config group of its primary config's defaults list (and
    `extra` {group: default}) with the options and the default. Read from the files, not
    composed, so it works while a required group (`model: ???`) is unset."""
    import yaml

    text = help_template(conf_dir, config_name, help_name)
    if text is not None:
        return text
    primary = yaml.safe_load((Path(conf_dir) / f"{config_name}.yaml").read_text()) or {}
    groups: dict[str, object] = {}
    for entry in primary.get("defaults", []):
        if isinstance(entry, dict):
            (key, default), = entry.items()
            if not key.startswith("override "):
                groups[key.removeprefix("optional ").split("@")[0].strip()] = default
    groups.update(extra or {})
    lines = [doc.strip(), "", f"Config groups (group=option; conf/{config_name}.yaml):"]
    for group, default in groups.items():
        state = "required" if default == "???" else "default: none" if default is None else f"default: {default}"
        lines.append(f"  {group}: {', '.join(_options(conf_dir, group))} ({state})")
    return "\n".join([*lines, "", footer])


def _composes(conf_dir: str, config_name: str, overrides: list[str]) -> bool:
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=conf_dir, version_base="1.3"):
            compose(config_name=config_name, overrides=overrides)
        return True
    except (HydraException, OmegaConfBaseException, ValueError, KeyError):
        return False
    finally:
        GlobalHydra.instance().clear()


def run_app(prog: str, conf_dir: str, config_name: str, hydra_main: Callable[[], object],
            validate: Callable[[object], object], argv: list[str] | None = None,
            after_preflight: Callable[[], None] | None = None, cells: CellsOf | None = group_cells,
            keep: Callable[[list[str], object], None] | None = None,
            after_run: Callable[[], None] | None = None, warm: Callable[[object], object] | None = None) -> None:
    """Validate every job of the command line, then hand it to Hydra; exit 1 if any job FAILED.

    `+experiment=x` is accepted as a synonym of `experiment=x` (the group is in the defaults list).
    `--help` is Hydra's, or `app_help` when Hydra could not compose the config to show it (a
    required group unset). Every tracking server the jobs name must answer before anything runs
    (`vip.tracking.check_reachable`). `cells`, `keep`: see `preflight`; `after_run` runs when
    Hydra returns or raises, or the checks fail (clean-up of what `warm` and `after_preflight`
    made). `warm(cfg)`, in a multirun,
    gets the first composed job and may start the launcher's workers (vip.warm_workers.start);
    they end with the command, the checks' failure included.
    A multirun says how many cells it checked, and how long that took."""
    argv = sys.argv[1:] if argv is None else argv
    argv = [a.replace("+experiment=", "experiment=", 1) if a.startswith("+experiment=") else a for a in argv]
    modes = list(dict.fromkeys(MODE_FLAGS[a] for a in argv if a in MODE_FLAGS))
    if len(modes) > 1:
        fail(prog, f"{' and '.join(modes)} cannot be given together: Hydra runs only one of --run, --multirun, "
                   "--cfg, --info and --shell-completion")
    if any(a in HELP_FLAGS for a in argv):  # help only: nothing is validated, loaded or contacted
        if not _composes(conf_dir, config_name, split_args(argv)[0]):
            print(app_help(sys.modules[hydra_main.__module__].__doc__ or prog, conf_dir, config_name))
        else:
            sys.argv = [sys.argv[0], *argv]
            hydra_main()
        raise SystemExit(0)
    # lazy: vip.tracking loads mlflow (~2.5 s); vip.report imports this module for `fail`, and its
    # --help and study= reports need no store
    from vip import tracking

    stores: dict[str, dict] = {}

    def checked(cfg):
        section = cfg.get("tracking") if isinstance(cfg, dict) else OmegaConf.select(cfg, "tracking")
        if OmegaConf.is_dict(section):
            section = OmegaConf.to_container(section, resolve=True)
        if isinstance(section, dict):
            stores.setdefault(f"{section.get('uri')} {section.get('registry_uri')}", section)
        return validate(cfg)

    multirun = split_args(argv)[1]
    t = time.perf_counter()
    if multirun:
        print(f"[{prog}] composing and validating every cell of the sweep before anything runs", flush=True)
    warmed: list = []

    def first_job(cfg) -> None:
        handle = warm(cfg) if warm is not None else None
        if handle is not None:
            warmed.append(handle)

    try:
        try:
            n = preflight(conf_dir, config_name, argv, checked, cells, keep, first_job=first_job)
            for section in stores.values():
                tracking.check_reachable(section)
        except (ConfigError, tracking.StoreUnreachable) as e:
            fail(prog, str(e))
        if multirun:
            print(f"[{prog}] {n} cells valid ({time.perf_counter() - t:.1f} s)", flush=True)
        if after_preflight is not None:
            after_preflight()
    except BaseException:
        for handle in warmed:  # nothing runs: the warmed workers end now
            handle.cancel()
        if after_run is not None:
            after_run()
        raise
    try:
        sys.argv = [sys.argv[0], *argv]
        hydra_main()
    finally:
        for handle in warmed:
            handle.wait()
        end_idle_workers()
        if after_run is not None:
            after_run()
    exit_on_failed_jobs(prog)


def end_idle_workers() -> None:
    """Once Hydra has returned, every job has ended and logged its results: the joblib launcher's
    worker processes idle. End them at once instead of letting each tear its interpreter down at
    exit (torch, ONNX Runtime, MLflow), which kept a sweep's command running ≈ 2 s after its
    sweep had ended (measured with strace)."""
    loky = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(loky, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=True, kill_workers=True)


def _first_line(e: Exception, base=None) -> str:
    """One line for a Hydra/OmegaConf composition error, with the options or keys that exist."""
    lines = [l.strip() for l in str(e).strip().splitlines() if l.strip()]
    msg = lines[0] if lines else type(e).__name__
    cause = e.__cause__
    if cause is not None and "not in struct" in str(cause):
        full_key = getattr(cause, "full_key", None) or msg.split("'")[1]
        parent = full_key.rpartition(".")[0]
        known = OmegaConf.select(base, parent) if base is not None and parent else None
        msg = f"{full_key} is not a known key"
        if known is not None and OmegaConf.is_dict(known):
            msg += f": expected one of {', '.join(str(k) for k in known.keys())}"
    if "Available options" in str(e):
        i = next(i for i, l in enumerate(lines) if l.startswith("Available options"))
        options = [l for l in lines[i + 1:] if not l.startswith(("Config search path", "provider="))]
        msg = f"{msg.rstrip('.')}; {lines[i].rstrip(':').lower()}: {', '.join(options)}"
    return msg


def _with_options(msg: str, conf_dir: str) -> str:
    """For "You must specify 'group'": list the group's options, nested folders included."""
    if "You must specify" not in msg or "'" not in msg:
        return msg
    group = msg.split("'")[1]
    options = _options(conf_dir, group)
    head = msg.split("; available options")[0]
    return f"{head}; available options: {', '.join(options)}" if options else head


def split_args(argv: list[str]) -> tuple[list[str], bool, bool]:
    """(overrides, multirun, informational) from a Hydra command line."""
    overrides, multirun, info = [], False, False
    skip = False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ("-m", "--multirun"):
            multirun = True
        elif a in ("--help", "-h", "--hydra-help", "--version", "--resolve", "--shell-completion", "-sc"):
            info = True
        elif a in HYDRA_FLAGS_WITH_VALUE:
            skip = True
            info = info or a in ("--info", "-i", "--cfg", "-c", "--package", "-p")
        elif a.startswith("-"):
            continue
        else:
            overrides.append(a)
    return overrides, multirun, info


def expand(overrides: list[str]) -> list[list[str]]:
    """All combinations of a multirun's sweep overrides (a,b,c / range(...) / choice(...))."""
    parsed = OverridesParser.create().parse_overrides(overrides)
    axes = []
    for o in parsed:
        key = o.get_key_element()
        if o.is_sweep_override():
            values = list(o.sweep_string_iterator())
        else:
            values = [o.get_value_element_as_str()]
        axes.append([f"{key}={v}" for v in values])
    return [list(c) for c in itertools.product(*axes)] if axes else [[]]


def _compose_for_sweep(conf_dir: str, config_name: str, combo: list[str], multirun: bool):
    """Compose one command-line combination. In a multirun, a mandatory group (`model: ???`) may
    be filled only by the experiment's `hydra.sweeper.params`: then compose with a stand-in option
    just to read those params — every job is composed again with its real values afterwards."""
    try:
        return compose(config_name=config_name, overrides=combo, return_hydra_config=True)
    except HydraException as e:
        msg = str(e)
        if not multirun or "You must specify" not in msg:
            raise
        group = msg.split("'")[1]
        options = sorted((Path(conf_dir) / group).rglob("*.yaml"))
        if not options:
            raise
        stand_in = options[0].relative_to(Path(conf_dir) / group).with_suffix("")
        cfg = compose(config_name=config_name, overrides=combo + [f"{group}={stand_in}"],
                      return_hydra_config=True)
        params = OmegaConf.select(cfg, "hydra.sweeper.params") or {}
        if group not in {str(k).lstrip("+~") for k in params}:
            raise e
        return cfg


# Composing one cell costs ~0.15 s (half of it Hydra's own config); from this many composes on
# (cells composed whole, or a sweep's parts: vip.compose_by_parts), the preflight runs them in
# forked processes, one per core (forking costs ~0.2 s).
PARALLEL_MIN = 16
_FORKED: dict = {}  # what `_compose_cell` needs, set before forking: config name, base config, conf dir


def _compose_cell(overrides: list[str]):
    """(the composed cell, None) or (None, the one-line reason it does not compose)."""
    cfg, msg = _compose_job(overrides)
    return cfg, None if msg is None else re.sub(r"^In '[^']*': ", "", msg)  # the label says where


def _compose_job(overrides: list[str]):
    """(the composed job, None) or (None, the one-line reason it does not compose, as the
    preflight reports a job's composition error)."""
    try:
        return compose(config_name=_FORKED["config_name"], overrides=overrides, return_hydra_config=True), None
    except (HydraException, OmegaConfBaseException) as e:
        return None, _with_options(_first_line(e, _FORKED["base"]), _FORKED["conf_dir"])


def _compose_cells(cells: list[list[str]]) -> list:
    """Each cell as (its resolved config, a plain dict, None) or (None, the reason it does not
    compose), in order; Hydra is called once per option where the cells differ only in options
    that write their own parts of the config (vip.compose_by_parts)."""
    return compose_by_parts.compose_cells(cells, _compose_whole)


def _compose_whole(cells: list[list[str]], one=_compose_cell) -> list:
    """`one` (`_compose_cell`) of each, in order: in this process, or for many cells on a machine
    with several cores in forked ones (they inherit Hydra's initialised config search path)."""
    workers = min(os.cpu_count() or 1, 8)
    if len(cells) < PARALLEL_MIN or workers < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [one(o) for o in cells]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork")) as pool:
        return list(pool.map(one, cells, chunksize=max(1, len(cells) // (4 * workers))))


def preflight(conf_dir: str, config_name: str, argv: list[str],
              validate: Callable[[object], object], cells: CellsOf | None = group_cells,
              keep: Callable[[list[str], object], None] | None = None,
              first_job: Callable[[object], None] | None = None) -> int:
    """Compose + validate every job of the command line; returns the number of cells validated.

    `cells(job, overrides)` says whether a composed job stands for several cells: None (it is one
    cell, validated as it is) or a list of (label, overrides), each composed and validated on its
    own; a composition error names the label. The default, `vip.config.group_cells`, expands a
    job with `pilots` or `assistants` set (a config without those keys, e.g. training's, is one
    cell per job); with `cells=None` every job is one cell. A group's cells reach `validate` as
    resolved plain dicts (vip.compose_by_parts: resolved once per cell); `keep(overrides, cell)`,
    if given, is called with each validated one (vip.composed_cells hands them to the jobs);
    `first_job(cfg)`, in a multirun, with the first job as composed (its `hydra` node included),
    before the rest is composed (vip.warm_workers starts the launcher's workers then)."""
    overrides, multirun, info = split_args(argv)
    if info:
        return 0
    GlobalHydra.instance().clear()
    base = None
    try:
        with initialize_config_dir(config_dir=conf_dir, version_base="1.3"):
            try:  # only used to list the known keys in error messages
                base = compose(config_name=config_name)
            except (HydraException, OmegaConfBaseException):
                base = None
            combos = expand(overrides) if multirun else [overrides]
            _FORKED.update(config_name=config_name, base=base, conf_dir=conf_dir)
            checked = 0
            pending: list[tuple[str, list[str]]] = []  # (label, overrides) of every cell of a group job
            for combo in combos:
                if checked + len(pending) >= MAX_COMBINATIONS:
                    break
                cfg = _compose_for_sweep(conf_dir, config_name, combo, multirun)
                if multirun:
                    vip_sweeper.check(OmegaConf.select(cfg, "hydra.sweeper"))
                if multirun and first_job is not None:  # once: the first job
                    first_job(cfg)
                    first_job = None
                sweep_params = OmegaConf.select(cfg, "hydra.sweeper.params") if multirun else None
                extra = [[]]
                if sweep_params:
                    given = {c.split("=", 1)[0].lstrip("+~") for c in combo}
                    pairs = [f"{k}={v}" for k, v in sweep_params.items() if k.lstrip("+~") not in given]
                    extra = expand(pairs)
                # the jobs the experiment's sweep params make of this combination, composed at once
                # (in forked processes when there are many: a training zoo's 40 jobs)
                extra = extra[:max(0, MAX_COMBINATIONS - checked - len(pending))]
                composed = iter(_compose_whole([combo + more for more in extra if more], _compose_job))
                for more in extra:
                    if checked + len(pending) >= MAX_COMBINATIONS:
                        break
                    job, msg = (cfg, None) if not more else next(composed)
                    if msg is not None:
                        raise ConfigError(msg)
                    parts = cells(job, combo + more) if cells is not None else None
                    if parts is None:
                        validate(job)
                        checked += 1
                        continue
                    pending.extend(parts[:MAX_COMBINATIONS - checked - len(pending)])
            for (label, cell_overrides), (cell, msg) in zip(pending, _compose_cells([o for _, o in pending])):
                if msg is not None:
                    raise ConfigError(f"{label}: {msg}")
                validate(cell)
                if keep is not None:
                    keep(cell_overrides, cell)
                checked += 1
            return checked
    except ConfigError:
        raise
    except (HydraException, OmegaConfBaseException, ValueError, KeyError) as e:
        raise ConfigError(_with_options(_first_line(e, base), conf_dir)) from None
    finally:
        GlobalHydra.instance().clear()
