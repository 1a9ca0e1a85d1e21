"""MLflow helpers: the store, the sweep's parent run, run naming, flattened params, resume keys.

MLflow 3.18 races when two processes create a fresh sqlite store at once, so the store and the
experiment are created in the main process (`SweepTracking.on_multirun_start`, a Hydra callback)
before any job starts; the callback also opens the sweep's parent run and hands its id to the
jobs through the environment (`VIP_PARENT_RUN_ID`); each cell logs a nested child run (a
cell-group job, `assistants=[...]`, one per cell, tagged `vip.cell_group`).

A killed process cannot end its runs, so every sweep, cell and training run records the process
that owns it (`vip.owner`: host, pid and the process's start time); when a sweep or a single run
starts, the RUNNING runs whose owner is gone are ended as KILLED with `vip.error = interrupted`
(`end_interrupted`). A run of a live process — another worker of a running sweep — is not.
"""
from __future__ import annotations

import atexit
import hashlib
import json
import logging
import os
import socket
import subprocess
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import mlflow
from hydra.experimental.callback import Callback
from mlflow.tracking import MlflowClient
from omegaconf import DictConfig, OmegaConf

from vip.baseline import fill_differences
from vip.mlflow_names import Tag, where

PARENT_ENV = "VIP_PARENT_RUN_ID"
LAST_SWEEP: dict = {}  # filled by SweepTracking.on_multirun_end: parent run id and child status counts
SWEEP_ENV = "VIP_SWEEP_ID"
# a file the sweep's parent writes both ids into as well, for worker processes started before the
# parent run existed (vip.warm_workers): a process inherits the environment only when it starts
SWEEP_FILE_ENV = "VIP_SWEEP_FILE"
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
for _noisy in ("mlflow.store.db.utils", "alembic", "alembic.runtime.migration"):
    logging.getLogger(_noisy).setLevel(logging.WARNING)  # store creation/migration chatter


def absolute_uri(uri: str) -> str:
    """Make a relative sqlite:/// or file path absolute (relative to the current directory)."""
    if uri.startswith("sqlite:///") and not uri.startswith("sqlite:////"):
        path = Path(uri[len("sqlite:///"):])
        return "sqlite:///" + str(path.resolve())
    if "://" not in uri:
        return str(Path(uri).resolve())
    return uri


class StoreUnreachable(RuntimeError):
    """A tracking or registry server does not answer; the message is one line naming the field."""


_ANSWERED: set[str] = set()  # server URIs this process has seen answer


def check_reachable(tracking: Mapping, timeout_s: float = 10.0) -> None:
    """Raise StoreUnreachable if an http(s) `tracking.uri` or `tracking.registry_uri` does not answer
    its /health within `timeout_s` — at once, instead of after MLflow's own retries (minutes) and
    instead of a "model not registered" for a registry nobody could ask. Stores on disk pass."""
    import urllib.error
    import urllib.request

    for field, expected in (("uri", "a running MLflow tracking server (make server starts one; "
                                    "tracking=server reads VIP_TRACKING_URI)"),
                            ("registry_uri", "a running MLflow server for the model registry (VIP_REGISTRY_URI)")):
        uri = str(tracking.get(field) or "")
        if not uri.startswith(("http://", "https://")) or uri in _ANSWERED:
            continue
        try:
            urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=timeout_s).close()
        except urllib.error.HTTPError:
            pass  # it answered (a proxy without /health, say): reachable
        except (urllib.error.URLError, OSError, ValueError) as e:
            reason = getattr(e, "reason", None) or e
            raise StoreUnreachable(f"tracking.{field}={uri!r} is unreachable ({reason}): expected {expected}") from None
        _ANSWERED.add(uri)


EXPERIMENT_KIND = "mlflow.experimentKind"  # MLflow 3's experiment-kind tag
# The kind tells MLflow 3's UI to open an experiment on its runs table, not on its GenAI trace pages.
KIND_VALUE = "custom_model_development"
DEFAULT_EXPERIMENT_ID = "0"  # the "Default" experiment MLflow creates with a store


def _tag_kind(client: MlflowClient, exp) -> None:
    """Give an experiment created without the kind tag (MLflow's Default, or one created by an
    earlier version of vip or by hand) the tag, so the UI opens it on its runs table too."""
    if exp is not None and exp.lifecycle_stage == "active" and EXPERIMENT_KIND not in (exp.tags or {}):
        try:
            client.set_experiment_tag(exp.experiment_id, EXPERIMENT_KIND, KIND_VALUE)
        except mlflow.exceptions.MlflowException:  # a read-only store or a race: the UI only asks once
            pass


def prepare_store(tracking: Mapping) -> str:
    """Point MLflow at the configured store, creating the store and experiment if needed.

    Returns the experiment id; StoreUnreachable if its server does not answer."""
    check_reachable(tracking)
    uri = absolute_uri(str(tracking["uri"]))
    if uri.startswith("sqlite:///"):
        Path(uri[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    mlflow.set_tracking_uri(uri)
    registry = tracking.get("registry_uri")
    mlflow.set_registry_uri(absolute_uri(str(registry)) if registry else uri)
    name = str(tracking.get("experiment", "vip"))
    client = MlflowClient()
    exp = client.get_experiment_by_name(name)
    if exp is not None:
        _tag_kind(client, exp)
        return exp.experiment_id
    root = tracking.get("artifact_root")
    location = None
    if root:
        root_path = Path(str(root))
        location = str(root_path) if "://" in str(root) else (root_path.resolve() / name).as_uri()
    try:
        exp_id = client.create_experiment(name, artifact_location=location, tags={EXPERIMENT_KIND: KIND_VALUE})
    except mlflow.exceptions.MlflowException:
        return client.get_experiment_by_name(name).experiment_id  # created meanwhile
    try:
        _tag_kind(client, client.get_experiment(DEFAULT_EXPERIMENT_ID))
    except mlflow.exceptions.MlflowException:  # a store without the Default experiment
        pass
    return exp_id


def flatten(d: Mapping, prefix: str = "") -> dict[str, str]:
    """Nested config → {"a.b.c": "value"} for MLflow params (values as strings, ≤ 6000 chars)."""
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        else:
            out[key] = str(v)[:6000]
    return out


def resume_key(semantic: Mapping[str, Any]) -> str:
    """Hash of the parts of a config that determine a cell's results."""
    blob = json.dumps(semantic, sort_keys=True, default=str).encode()
    return hashlib.sha1(blob).hexdigest()[:16]


@lru_cache(maxsize=1)
def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


INTERRUPTED = "interrupted"  # the `vip.error` of a run whose process died before it could end it
OWNED_KINDS = ("sweep", "cell", "train")  # the runs this package creates and ends itself


def _proc_stat(pid: int) -> tuple[str, str] | None:
    """(state, start time in clock ticks since boot) of a process, from /proc; None without it."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    except OSError:
        return None
    return fields[0], fields[19]


@lru_cache(maxsize=1)
def _boot_id() -> str:
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""


def owner() -> str:
    """This process as `host/pid/start`: the start time (boot id and clock ticks, on Linux) tells
    a reused pid from the process that created the run."""
    stat = _proc_stat(os.getpid())
    return f"{socket.gethostname()}/{os.getpid()}/{f'{_boot_id()}:{stat[1]}' if stat else ''}"


def owner_alive(tag: str | None) -> bool | None:
    """Whether the process of an owner tag still runs: True or False on its own host, None on
    another host (not knowable from here). A run without the tag (created before owners were
    recorded) has no live owner."""
    if not tag:
        return False
    host, _, rest = tag.partition("/")
    pid_text, _, start = rest.partition("/")
    if host != socket.gethostname() or not pid_text.isdigit():
        return None
    pid = int(pid_text)
    stat = _proc_stat(pid)
    if stat is not None:  # a zombie has exited; a different start time is another process
        return stat[0] not in ("Z", "X") and (not start or start == f"{_boot_id()}:{stat[1]}")
    if Path("/proc/self/stat").exists():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return True


def end_interrupted(experiment_id: str) -> list[str]:
    """End the experiment's RUNNING sweep, cell and training runs whose owner process is gone as
    KILLED, tagged `vip.error = interrupted`; returns their names. Runs of live processes (the
    workers of a sweep that is running) and of other hosts are left as they are."""
    client = MlflowClient()
    ended = []
    for r in client.search_runs([experiment_id], filter_string="attributes.status = 'RUNNING'",
                                max_results=50000):
        tags = r.data.tags
        if tags.get(Tag.KIND) in OWNED_KINDS and owner_alive(tags.get(Tag.OWNER)) is False:
            client.set_tag(r.info.run_id, Tag.ERROR, INTERRUPTED)
            client.set_terminated(r.info.run_id, "KILLED")
            seed = f" seed={tags[Tag.SEED]}" if Tag.SEED in tags else ""
            seed = "" if seed and r.info.run_name.endswith(seed) else seed  # a training run names its seed
            ended.append(f"{r.info.run_name}{seed} ({r.info.run_id})")
    if ended:
        print(f"[vip] {len(ended)} interrupted runs (their processes are gone) ended as KILLED: {', '.join(ended)}")
    return ended


def finished_run_with_key(experiment_id: str | list[str], key: str):
    """The newest FINISHED run with this resume key in the experiment (or experiments), or None."""
    runs = finished_runs_with_key(experiment_id, key, max_results=1)
    return runs[0] if runs else None


def finished_runs_with_key(experiment_id: str | list[str], key: str, max_results: int = 100) -> list:
    """The FINISHED runs with this resume key in the experiment (or experiments), newest first."""
    return MlflowClient().search_runs(
        [experiment_id] if isinstance(experiment_id, str) else list(experiment_id),
        filter_string=f"{where(Tag.RESUME_KEY, key)} and attributes.status = 'FINISHED'",
        max_results=max_results,
        order_by=["attributes.start_time DESC"],
    )


def reserve_sweep_file(folder: str) -> None:
    """Before the workers start: name the file (in `folder`) the sweep's ids will be written to."""
    os.environ[SWEEP_FILE_ENV] = str(Path(folder) / "sweep.json")


def sweep_ids() -> tuple[str | None, str]:
    """In a job: (the sweep's parent run id or None, the sweep id or ""), from the environment or,
    in a worker started before the parent run existed, from the file named by SWEEP_FILE_ENV."""
    parent, path = os.environ.get(PARENT_ENV), os.environ.get(SWEEP_FILE_ENV)
    if parent is None and path:
        try:
            ids = json.loads(Path(path).read_text())
            return ids["parent"], ids["sweep"]
        except (OSError, ValueError, KeyError):  # no sweep wrote it (a single run): not nested
            pass
    return parent, os.environ.get(SWEEP_ENV, "")


def _abandon_parent(run_id: str) -> None:
    """At exit: a parent run whose sweep never reached its end (launcher error, Ctrl-C) is FAILED."""
    if os.environ.get(PARENT_ENV) == run_id:
        try:
            MlflowClient().set_terminated(run_id, "FAILED")
        except Exception:  # the store may be gone; nothing more to do at exit
            pass


class SweepTracking(Callback):
    """Hydra callback: create store + experiment, end interrupted runs and open a parent run
    before any job starts."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        end_interrupted(prepare_store(OmegaConf.to_container(config.tracking, resolve=True)))

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        exp_id = prepare_store(OmegaConf.to_container(config.tracking, resolve=True))
        end_interrupted(exp_id)
        sweep_dir = str(config.hydra.sweep.dir)
        sweep_id = Path(sweep_dir).name
        exp_name = OmegaConf.select(config, "experiment_name", default=None)
        run = MlflowClient().create_run(exp_id, run_name=f"sweep {exp_name or ''} {sweep_id}".replace("  ", " "),
                                        tags={Tag.KIND: "sweep", Tag.SWEEP_ID: sweep_id,
                                              Tag.GIT_COMMIT: git_commit(), Tag.SWEEP_DIR: sweep_dir,
                                              Tag.OWNER: owner()})
        os.environ[PARENT_ENV] = run.info.run_id
        os.environ[SWEEP_ENV] = sweep_id
        path = os.environ.get(SWEEP_FILE_ENV)
        if path:  # written whole, then renamed: a job never reads half a file
            Path(path + ".tmp").write_text(json.dumps({"parent": run.info.run_id, "sweep": sweep_id}))
            os.replace(path + ".tmp", path)
        atexit.register(_abandon_parent, run.info.run_id)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        run_id = os.environ.pop(PARENT_ENV, None)
        os.environ.pop(SWEEP_ENV, None)
        if run_id:
            client = MlflowClient()
            children = client.search_runs([client.get_run(run_id).info.experiment_id],
                                          filter_string=f"tags.`mlflow.parentRunId` = '{run_id}'",
                                          max_results=50000)
            counts: dict[str, int] = {}
            for r in children:
                counts[r.info.status] = counts.get(r.info.status, 0) + 1
            for status, n in counts.items():
                client.set_tag(run_id, f"vip.children_{status.lower()}", str(n))

            exp_id = client.get_run(run_id).info.experiment_id
            for key in sorted({r.data.tags.get(Tag.BASELINE_KEY) for r in children} - {None}):
                fill_differences(exp_id, key)
            client.set_terminated(run_id, "FINISHED")
            LAST_SWEEP.clear()
            LAST_SWEEP.update(parent_run_id=run_id, counts=counts)


# ---------------------------------------------------------------------------------------------
# The MLflow UI: a link to a comparison (`python -m vip.tracking ui-url`, printed by `make ui`)

UI_EXPERIMENT = "digital_twins"  # the grid's experiment (conf/experiment/digital_twins.yaml)
UI_PILOT = "good_mars"
UI_METRIC = "diff_crashes"       # an assisted cell's crashes minus its solo baseline's (vip.baseline)
# The runs table's columns in the link's view: the crash difference, its paired p, the cell's own
# crashes, the other Table-3 differences, and the tags that tell cells of one pilot apart.
UI_COLUMNS = ("metrics.`diff_crashes`", "metrics.`diff_p_crashes`", "metrics.`crashes`",
              "metrics.`diff_pct_destab`", "metrics.`diff_mean_abs_theta_deg`",
              *(f"tags.`{t}`" for t in (Tag.RULE, Tag.SEED, Tag.N_TRIALS, Tag.CRASH_PREDICTOR)))
# MLflow 3.18's UI keeps a workflow switch (GenAI | Model training) in the browser and shows an
# experiment as the switch says; the link sets it, as the switch itself does, to model training.
UI_WORKFLOW = "machine_learning"
# A view the UI shares (its Share button): an experiment tag `<prefix><key>` holding the view as
# JSON, opened by `?viewStateShareKey=<key>`.
UI_VIEW_TAG = "mlflow.sharedViewState."


def ui_search(pilot: str | None, metric: str = UI_METRIC) -> dict:
    """The runs table's search of a link: one pilot's cells (the sweeps' parent runs left out),
    `metric` lowest first — the assistants that remove the most crashes on top, the solo cell
    (which has no difference) last. Keys as the UI writes them into its address."""
    clause = where(Tag.KIND, "cell") + (f" and {where(Tag.PILOT, pilot)}" if pilot else "")
    return {"searchFilter": clause, "orderByKey": f"metrics.`{metric}`", "orderByAsc": True}


def _runs_page(base: str, experiment_id: str, params: Mapping) -> str:
    from urllib.parse import quote, urlencode

    query = urlencode({k: str(v).lower() if isinstance(v, bool) else v for k, v in params.items()},
                      quote_via=quote)
    return f"{base.rstrip('/')}/#/experiments/{experiment_id}/runs?{query}"


def ui_url(experiment_id: str, pilot: str | None = None, base: str = "http://127.0.0.1:5000",
           metric: str = UI_METRIC) -> str:
    """The runs table of an experiment, searched as `ui_search` says, all in the address (the
    table's default columns): a link that needs nothing written to the store."""
    return _runs_page(base, experiment_id, {**ui_search(pilot, metric), "workflowType": UI_WORKFLOW})


def ui_view_url(client: MlflowClient, experiment_id: str, pilot: str | None = None,
                base: str = "http://127.0.0.1:5000", metric: str = UI_METRIC) -> str:
    """Like `ui_url`, with the crash differences and the cells' tags as columns (`UI_COLUMNS`):
    the view is stored as a shared view of the experiment (a tag named by a hash of the view, so
    asking twice writes one tag) and the link opens it. A store that takes no tag gets `ui_url`."""
    view = {**ui_search(pilot, metric), "selectedColumns": list(UI_COLUMNS)}
    text = json.dumps(view, sort_keys=True)
    key = "vip-" + hashlib.sha256(text.encode()).hexdigest()[:12]
    try:
        if client.get_experiment(experiment_id).tags.get(UI_VIEW_TAG + key) != text:
            client.set_experiment_tag(experiment_id, UI_VIEW_TAG + key, text)
    except mlflow.exceptions.MlflowException:  # a read-only store: the address carries the search
        return ui_url(experiment_id, pilot, base, metric)
    return _runs_page(base, experiment_id, {"viewStateShareKey": key, "workflowType": UI_WORKFLOW})


def ui_links(uri: str, experiment: str = UI_EXPERIMENT, pilot: str | None = None,
             base: str = "http://127.0.0.1:5000") -> list[str]:
    """Lines naming the UI and a link to `pilot`'s cells of `experiment` by crash difference (the
    experiment id read from the store; without `pilot`, `UI_PILOT` or else any pilot it holds).
    Experiments of an older store that lack the kind tag get it, so the UI opens their runs table."""
    uri = absolute_uri(uri)
    if uri.startswith("sqlite:///") and not Path(uri[len("sqlite:///"):]).exists():
        return [f"MLflow UI: {base} (the store {uri} is empty: run something first, e.g. make smoke)"]
    mlflow.set_tracking_uri(uri)
    client = MlflowClient()
    for e in client.search_experiments():
        _tag_kind(client, e)
    exp = client.get_experiment_by_name(experiment)
    lines = [f"MLflow UI: {base}"]
    if exp is None:
        return lines + [f"  (no experiment '{experiment}' in the store yet: make grid fills it)"]
    if pilot is None:
        cells = where(Tag.KIND, "cell")
        found = (client.search_runs([exp.experiment_id], f"{cells} and {where(Tag.PILOT, UI_PILOT)}", max_results=1)
                 or client.search_runs([exp.experiment_id], cells, max_results=1))
        pilot = found[0].data.tags.get(Tag.PILOT) if found else UI_PILOT
    return lines + [f"  {experiment}, pilot {pilot}, assistants by crash difference (assisted − solo, lowest first):",
                    f"  {ui_view_url(client, exp.experiment_id, pilot, base)}"]


def main(argv: list[str] | None = None) -> int:
    import argparse

    p = argparse.ArgumentParser(prog="python -m vip.tracking",
                                description="Links into the MLflow UI for a store (make ui prints them).")
    sub = p.add_subparsers(dest="cmd", required=True)
    u = sub.add_parser("ui-url", help="print the UI's address and a link to one pilot's grid cells sorted by "
                                      f"crash difference ({UI_METRIC})")
    u.add_argument("--uri", default="sqlite:///outputs/mlflow.db", help="tracking store (default %(default)s)")
    u.add_argument("--experiment", default=UI_EXPERIMENT, help="experiment (default %(default)s)")
    u.add_argument("--pilot", default=None, help=f"pilot (default {UI_PILOT}, else any pilot of the experiment)")
    u.add_argument("--base", default="http://127.0.0.1:5000", help="the UI's address (default %(default)s)")
    a = p.parse_args(argv)
    print("\n".join(ui_links(a.uri, a.experiment, a.pilot, a.base)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
