"""Cells of the co-performance study, run: compose, validate, skip what is done, simulate, log.

The library behind `python -m vip.run` (vip/run.py, the entry point). One cell = pilot ×
assistant × crash predictor × trial parameters → B trials simulated in lockstep → per-trial and
per-cell metrics → one MLflow run (nested under the sweep's parent run in multirun mode).

A job with `assistants=[a,b,...]`, `pilots=[p,q,...]` and/or `responses=[r,s,...]` is a *cell
group*: every listed pilot (or the job's pilot) × every listed assistant (or the job's assistant)
× every listed pilot-response rule (or the job's), each cell composed as `pilot=<entry>
assistant=<entry> response=<entry>` with the job's other overrides, all simulated in one engine call
(`vip.sim.engine.simulate_cells`: each pilot and each assistant network runs once per update for
all the cells it is in, the crash predictor once for all) and logged as separate runs, the same
runs the cells give as one job each.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig

from vip import composed_cells, metrics, registry, tracking
from vip.baseline import SOLO, copied_numbers, difference_metrics, fill_differences, finished_solo, solo_to_copy
from vip.cli import fail
from vip.config import (CONF_DIR, RunConfig, build_policy, config_yaml, cell_overrides, group_choices, group_members,
                        to_container, validate)
from vip.mlflow_names import Artifact, Tag
from vip.models.threads import one_torch_thread
from vip.policies.inference import REFERENCE
from vip.registry import parse, resolved_models
from vip.sensitivity import rule_label
from vip.sim.coperf import RULE_FIELDS
from vip.sim.engine import CrashGate, simulate_cells

MODEL_ROLES = ("pilot", "assistant", "crash_predictor")  # the config sections that may name a registered model


def semantic_config(c: dict) -> dict:
    """The parts of a resolved config that determine a cell's numbers (the resume key's input):
    the config sections plus, for each section naming a registered model, the version (and the
    twin's network and sampling spread) it resolves to now — re-selected twins or retrained
    assistants change the key, so their cells rerun instead of reusing another model's numbers.
    Needs the cell's tracking store to be current (`tracking.prepare_store`).

    The inference runtime is part of it only when it is not torch (`inference_view`)."""
    s = {k: c[k] for k in ("physics", "trial", *MODEL_ROLES)}
    for role in MODEL_ROLES:
        s[role] = key_view(s[role], role, c.get("profile"))
    for role, version in resolved_models({k: s[k] for k in MODEL_ROLES}).items():
        s[role] = {**s[role], "resolved_model": version}
    view = inference_view(c.get("inference"))
    return s if view is None else {**s, "inference": view}


def inference_view(section: dict | None) -> dict | None:
    """The `inference` section as the keys read it: None for torch (the reference, and what every
    cell ran before the runtime could be chosen, so those stores keep their keys), else the runtime
    (with its table under auto). Another runtime's outputs agree with torch's within 1e-6 per call
    but not bit for bit, and the dynamics carry such differences on, so its cells are other runs;
    their solo baselines are their own runtime's (`baseline_key`)."""
    runtime = (section or {}).get("runtime", REFERENCE)  # a config without the section ran torch
    if runtime == REFERENCE:
        return None
    return {"runtime": runtime, **({"auto": section["auto"]} if runtime == "auto" else {})}


def key_view(section: dict, role: str, profile: str | None) -> dict:
    """A config section as the resume key reads it: a model named by the training profile's
    alias (`models:/vip-rl-sac@quick`) is written as configs named it before they named the alias
    — the bare model, its newest version (`models:/vip-rl-sac`; the crash predictor without the
    prefix, `vip-crash-gru`). The spelling carries nothing the key needs (the version a
    `models:/` reference resolves to is added to the key), and the old one keeps the keys of the
    cells a store already holds, so a rerun skips them instead of adding a second run per cell."""
    model = section.get("model") if isinstance(section, dict) else None
    if not profile or not isinstance(model, str) or not model.startswith("models:/"):
        return section
    name, alias, _ = parse(model)
    if alias != profile:
        return section
    return {**section, "model": name if role == "crash_predictor" else f"models:/{name}"}


def baseline_key(semantic: dict) -> str:
    """Cells sharing physics, trial parameters and pilot (and a runtime other than torch) pair
    trial by trial with one solo baseline."""
    return tracking.resume_key({k: semantic[k] for k in ("physics", "trial", "pilot", "inference") if k in semantic})


def solo_key(semantic: dict) -> str:
    """A solo cell's resume key without the pilot-response rule (`RULE_FIELDS`, which a solo row
    never reads): the solo cells of one pilot under different rules share it, and their numbers
    are the same, so a sweep over rules simulates each solo once (`run_cells`)."""
    trial = {k: v for k, v in semantic["trial"].items() if k not in RULE_FIELDS}
    return tracking.resume_key({**semantic, "trial": trial})


def build_cell(rc: RunConfig):
    """Instantiate the cell's policies (pilot, assistant or None, crash gate or None), their
    networks on the cell's inference runtime."""
    pilot, assistant, gate = build_policy(rc.pilot, "pilot"), build_policy(rc.assistant, "assistant"), build_gate(rc)
    use_runtime(rc, [pilot, assistant, gate])
    return pilot, assistant, gate


def build_gate(rc: RunConfig):
    """The cell's crash gate (predictor + thresholds), or None without a predictor."""
    spec = rc.crash_predictor
    if spec.target is None:
        return None
    predictor = build_policy({"_target_": spec.target, **spec.kwargs}, "crash_predictor")
    return CrashGate(predictor=predictor, gate=spec.gate, evaluate=spec.evaluate)


def simulate_cell(rc: RunConfig):
    """Simulate one cell; returns (TrialLog, per-trial metrics frame, aggregate dict, timings)."""
    (log,), timings = simulate_group([rc])
    frame, per_trial, agg, t_metrics = cell_metrics(log)
    return log, frame, per_trial, agg, {**timings, "time_metrics_s": t_metrics}


def simulate_group(rcs: list[RunConfig]):
    """Simulate cells that share physics, crash predictor and trials (count, duration, seed) in one
    engine call; their pilot-response rules may differ (a group listing `responses`).

    Each distinct pilot config and each distinct assistant config is built once, and that one
    instance serves every cell that uses it (so the engine evaluates it once per update for all
    their rows, whatever their rule); the crash gate is built once. Returns (one TrialLog per
    cell, {"time_build_s", "time_simulate_s"} of the whole call)."""
    first = rcs[0]
    for rc in rcs[1:]:  # the trials' count, duration and seed the engine checks (simulate_cells)
        if (rc.physics, rc.crash_predictor, rc.inference) != (first.physics, first.crash_predictor, first.inference):
            raise ValueError("cells simulated together must share physics, crash_predictor and inference")
    t0 = time.perf_counter()
    built: dict[tuple[str, str], object] = {}

    def policy(section: dict, role: str):
        key = (role, json.dumps(section, sort_keys=True, default=str))
        if key not in built:
            built[key] = build_policy(section, role)
        return built[key]

    pilots = [policy(rc.pilot, "pilot") for rc in rcs]
    assistants = [policy(rc.assistant, "assistant") for rc in rcs]
    gate = build_gate(first)
    use_runtime(first, [*built.values(), gate])
    _single_thread_torch()
    t1 = time.perf_counter()
    stats: dict = {}
    logs = simulate_cells(first.physics, [rc.trial for rc in rcs], pilots, assistants, gate, stats=stats)
    return logs, {"time_build_s": t1 - t0, "time_simulate_s": time.perf_counter() - t1,
                  **{f"time_{k}": v for k, v in stats.items() if k.endswith("_s")}}


def use_runtime(rc: RunConfig, policies: list) -> None:
    """Put each built network policy (and a gate's predictor) on the cell's `inference` runtime,
    once per object: the policies are built on torch, and exporting for another runtime happens
    here (cached per model and process, vip.policies.onnx_runtime). Non-network policies have no
    `use_runtime` and are left as they are."""
    if rc.inference.runtime == REFERENCE:
        return
    seen: set[int] = set()
    for p in policies:
        p = p.predictor if isinstance(p, CrashGate) else p
        hook = getattr(p, "use_runtime", None)
        if hook is not None and id(p) not in seen:
            seen.add(id(p))
            hook(rc.inference)


def cell_metrics(log):
    """(long frame, per-trial metrics, aggregates, seconds it took) of one cell's log."""
    t = time.perf_counter()
    frame = log.to_frame()
    per_trial = metrics.per_trial(frame)
    return frame, per_trial, metrics.aggregate(per_trial), time.perf_counter() - t


def _single_thread_torch() -> None:
    """One torch thread per job: two busy threads per job on two cores slow a sweep down ~4×."""
    if "torch" in sys.modules:
        one_torch_thread()


@dataclass
class Cell:
    """One cell of a job: its composed config, validated parts, resume key and run."""

    cfg: DictConfig
    rc: RunConfig
    container: dict
    key: str
    baseline: str
    name: str
    run_id: str | None = None
    models: dict = field(default_factory=dict)  # role → the registered version its `models:/` reference names now
    solo_key: str | None = None  # a solo cell's key without the pilot-response rule (`solo_key`)

    @property
    def solo(self) -> bool:
        """A solo baseline cell (vip.baseline): its assisted cells' differences are taken from it."""
        return self.rc.assistant["name"] == SOLO


def prepare_cell(cfg: DictConfig) -> Cell:
    """Validate a cell's composed config and derive its resume key, baseline key and run name."""
    return prepare_cells([cfg])[0]


def prepare_cells(cfgs: list[DictConfig]) -> list[Cell]:
    """`prepare_cell` for each config of a group: the store made current once for each distinct
    `tracking` section, each model reference resolved once (vip.registry.resolving_once)."""
    cells, ready = [], None
    with registry.resolving_once():
        for cfg in cfgs:
            rc = validate(cfg)
            if rc.tracking != ready:
                tracking.prepare_store(rc.tracking)  # the registry the cell's models resolve in
                ready = rc.tracking
            cells.append(_prepared(cfg, rc))
    return cells


def _prepared(cfg: DictConfig, rc: RunConfig) -> Cell:
    container = to_container(cfg)  # resolved once, without the hydra node
    semantic = semantic_config(container)
    cell = Cell(cfg, rc, container, key=tracking.resume_key(semantic), baseline=baseline_key(semantic),
                name=f"{rc.pilot['name']}/{rc.assistant['name']}",
                models=resolved_models({role: container[role] for role in MODEL_ROLES}))
    if cell.solo:
        cell.solo_key = solo_key(semantic)
    return cell


def compose_group(members: dict[str, list[str]]) -> list[DictConfig]:
    """Inside a Hydra job: the config of each cell of a group, composed from the job's own
    overrides with `pilot=<option> assistant=<option>` (`vip.config.cell_overrides`) — or, when
    the sweep's preflight composed it already, that config (vip.composed_cells)."""
    from hydra import compose
    from hydra.core.hydra_config import HydraConfig

    hc = HydraConfig.get()
    overrides = list(hc.overrides.task)
    cells = []
    for choice in group_choices(members):
        mine = cell_overrides(overrides, choice)
        cfg = composed_cells.lookup(mine)
        cells.append(cfg if cfg is not None else compose(config_name=hc.job.config_name, overrides=mine))
    return cells


def run_cell(cfg: DictConfig):
    """Hydra task: one cell → one MLflow run; with `pilots` and/or `assistants` set, a cell group
    → one run per cell.

    A group (each listed pilot, or the job's pilot, × each listed assistant, or the job's
    assistant) composes and validates each cell's config, skips the cells already FINISHED with
    the same resume key (unless force=true), simulates the others in one `simulate_group` call
    and logs each as its own run, exactly as a single cell is logged. A failing cell is recorded
    FAILED and the sweep (and the rest of the group) goes on; outside a sweep the first error is
    raised after every cell is recorded."""
    members = group_members(cfg)
    if members is None:
        result = run_cells([prepare_cell(cfg)], grouped=False)
        return next(iter(result.values()))
    t = time.perf_counter()
    cells = prepare_cells(compose_group(members))
    return run_cells(cells, grouped=True, prepare_s=time.perf_counter() - t)


def run_cells(cells: list[Cell], grouped: bool, prepare_s: float = 0.0) -> dict:
    """Skip finished cells, simulate the rest together and log one run per cell.

    Timing metrics of a cell run (seconds): `time_build_s` and `time_simulate_s` are the cell's
    share (1/n) of building the policies and of the one engine call for the n cells simulated
    together, `time_metrics_s` the cell's own metrics; `group_time_build_s`,
    `group_time_simulate_s` and `group_cells` = n are the whole call's (n = 1 for a single cell),
    and a group's cells also log `group_time_prepare_s` (composing and validating its configs).
    A cell whose numbers a FINISHED run already holds is not simulated (`copyable` says when): the
    same cell in another experiment of the store (the same resume key: a sensitivity sweep's
    cells under the grid's rule and trials are the grid's), or, for a solo cell, another rule's
    solo cell (the same `solo_key`). Its run gets that run's per-trial metrics, the aggregates of
    them, zero build and simulate time and the tag `vip.copy_of` or `vip.solo_copy_of`.
    Returns {run name: aggregates | {"skipped": run id} | {"failed": error}}."""
    from mlflow.tracking import MlflowClient

    exp_id = tracking.prepare_store(cells[0].rc.tracking)  # the cells of a group share `tracking`
    parent, sweep_id = tracking.sweep_ids()
    client = MlflowClient()
    # the store's other experiments, searched with this one (one query per cell, as before)
    others = [e.experiment_id for e in client.search_experiments() if e.experiment_id != exp_id] \
        if any(copyable(c) for c in cells) else []
    results: dict = {}
    todo = []
    copies: dict[str, tuple[str, str, object]] = {}  # name → (tag, run id it names, per-trial metrics)
    for cell in cells:
        found = [] if cell.rc.force else tracking.finished_runs_with_key(
            [exp_id, *others] if copyable(cell) else exp_id, cell.key)
        done = next((r for r in found if r.info.experiment_id == exp_id), None)
        if done is not None:
            print(f"[vip] {cell.name} seed={cell.rc.trial.seed}: already FINISHED as run {done.info.run_id} "
                  f"(same resume key {cell.key}); skipped (force=true reruns it)")
            results[cell.name] = {"skipped": done.info.run_id}
            continue
        todo.append(cell)
        if found:  # the same cell, FINISHED in another experiment
            copies[cell.name] = (Tag.COPY_OF, *copied_numbers(client, found[0]))
        elif cell.solo_key is not None and copyable(cell):
            solo = solo_to_copy(exp_id, cell.solo_key)
            if solo is not None:
                copies[cell.name] = (Tag.SOLO_COPY_OF, *solo)
    if not todo:
        return results
    group_id = None
    errors: list[Exception] = []
    started = []
    for cell in todo:
        try:
            _start_run(client, exp_id, cell, parent, sweep_id, group_id if grouped else None,
                       copy=copies[cell.name][:2] if cell.name in copies else None)
            if grouped and group_id is None:
                group_id = cell.run_id
                client.set_tag(cell.run_id, Tag.CELL_GROUP, group_id)
        except Exception as e:  # e.g. its params could not be logged: that cell failed
            if cell.run_id is None:
                raise
            results[cell.name] = _fail(client, cell, e)
            errors.append(e)
            continue
        started.append(cell)
    copied = [c for c in started if c.name in copies]
    todo = [c for c in started if c.name not in copies]
    try:
        logs, group = simulate_group([c.rc for c in todo]) if todo else ([], {})
    except Exception as e:  # nothing simulated: every cell of the call failed
        for cell in todo:
            results[cell.name] = _fail(client, cell, e)
        errors.append(e)
        logs = []
    n = len(todo)
    shared = {"time_build_s": 0.0, "time_simulate_s": 0.0}
    if logs:
        shared = {k: v / n for k, v in group.items()}
        shared.update({f"group_{k}": v for k, v in group.items()}, group_cells=n)
        if grouped:
            shared["group_time_prepare_s"] = prepare_s
    solos: dict[str, tuple | None] = {}  # baseline key → (solo run id, per-trial, aggregates) or None
    unfilled: set[str] = set()  # baselines whose assisted cells were logged without differences
    # copies and simulated cells, the solos first: the assisted cells' differences read them
    for cell, log in sorted([(c, None) for c in copied] + list(zip(todo, logs)), key=lambda c: not c[0].solo):
        try:
            if log is None:  # a copy
                t = time.perf_counter()
                tag, origin, per_trial = copies[cell.name]
                frame, agg = None, metrics.aggregate(per_trial)
                timings = {"time_build_s": 0.0, "time_simulate_s": 0.0, "time_metrics_s": time.perf_counter() - t}
                how = (f"not simulated: the numbers of run {origin}, "
                       + ("the same cell in another experiment" if tag == Tag.COPY_OF else "another rule's same solo cell"))
            else:
                frame, per_trial, agg, t_metrics = cell_metrics(log)
                timings = {**shared, "time_metrics_s": t_metrics}
                how = f"{timings['time_simulate_s']:.2f} s{f' of {n} cells simulated together' if n > 1 else ''}"
            diffs = {}
            if not cell.solo:
                if cell.baseline not in solos:  # not simulated here: an earlier job's, if FINISHED
                    found = finished_solo(exp_id, cell.baseline)
                    solos[cell.baseline] = None if found is None else (*found, metrics.aggregate(found[1]))
                solo = solos[cell.baseline]
                if solo is None:
                    unfilled.add(cell.baseline)
                else:
                    diffs = {"differences": difference_metrics(per_trial, solo[1], agg, solo[2]), "solo_run": solo[0]}
            _log_cell(client, cell.run_id, cell.cfg, cell.container, log, frame, per_trial, agg, timings,
                      cell.rc.tracking, **diffs)
            client.set_terminated(cell.run_id, "FINISHED")
            if cell.solo:
                solos[cell.baseline] = (cell.run_id, per_trial, agg)
            results[cell.name] = agg
            print(f"[vip] {cell.name} seed={cell.rc.trial.seed}: crashes={agg['crashes']:.0f} "
                  f"mean|θ|={agg['mean_abs_theta_deg']:.1f}° ({how})")
        except Exception as e:  # record, then go on with the other cells
            results[cell.name] = _fail(client, cell, e)
            errors.append(e)
    # Differences still missing: this job's assisted cells logged before their solo was FINISHED,
    # and other jobs' assisted cells of a solo logged here — in a sweep, its end fills every
    # baseline of its cells anyway (vip.tracking.SweepTracking), so those are left to it.
    solo_here = ({c.baseline for c in todo if c.solo} if logs else set()) | {c.baseline for c in copied}
    for key in sorted(unfilled | (set() if parent is not None else solo_here)):
        try:
            fill_differences(exp_id, key)
        except Exception as e:  # derived numbers: the sweep's end (or a rerun) fills the gap
            print(f"[vip] differences for baseline {key} not filled now: {type(e).__name__}: {e}",
                  file=sys.stderr)
    if errors and parent is None:
        raise errors[0]
    return results


def copyable(cell: Cell) -> bool:
    """Whether a cell may take a FINISHED run's numbers instead of being simulated (`run_cells`):
    not when forced (force=true reruns it), and not when it logs its trial log or phase plot,
    which come from a simulated trial log."""
    t = cell.rc.tracking
    return not cell.rc.force and not t.get("log_trials", True) and not t.get("log_plots", True)


def _start_run(client, exp_id: str, cell: Cell, parent: str | None, sweep_id: str, group_id: str | None,
               copy: tuple[str, str] | None = None) -> None:
    """Create the cell's run (RUNNING; sets `cell.run_id`) with its tags and params, as
    `mlflow.start_run` + `mlflow.log_params` would."""
    from mlflow.entities import Param
    from mlflow.tracking.context import registry as context_registry
    from mlflow.utils.mlflow_tags import MLFLOW_PARENT_RUN_ID, MLFLOW_RUN_NAME

    rc = cell.rc
    tags = {
        Tag.KIND: "cell",
        Tag.RESUME_KEY: cell.key,
        Tag.BASELINE_KEY: cell.baseline,
        Tag.PILOT: rc.pilot["name"],
        Tag.ASSISTANT: rc.assistant["name"],
        Tag.CRASH_PREDICTOR: str(cell.cfg.crash_predictor.name),
        Tag.SEED: str(rc.trial.seed),
        Tag.N_TRIALS: str(rc.trial.n_trials),
        Tag.RULE: rule_label(rc.trial.follow, rc.trial.reaction_delay_s, rc.trial.ref_frame_rate_hz,
                               rc.trial.acceptance_prob),
        Tag.PROFILE: str(cell.container.get("profile", "")),
        Tag.INFERENCE_RUNTIME: rc.inference.runtime,
        Tag.GIT_COMMIT: tracking.git_commit(),
        Tag.SWEEP_ID: sweep_id,
        Tag.OWNER: tracking.owner(),
        MLFLOW_RUN_NAME: cell.name,
    }
    for role, version in cell.models.items():  # e.g. vip.assistant_model = vip-rl-sac/3 (what @quick named)
        tags[f"vip.{role}_model"] = version
    if group_id is not None:
        tags[Tag.CELL_GROUP] = group_id
    if cell.solo_key is not None:
        tags[Tag.SOLO_KEY] = cell.solo_key
    if copy is not None:  # (vip.copy_of or vip.solo_copy_of, the run whose numbers it takes)
        tags[copy[0]] = copy[1]
    if parent is not None:
        tags[MLFLOW_PARENT_RUN_ID] = parent
    run = client.create_run(exp_id, run_name=cell.name, tags=context_registry.resolve_tags(tags))
    cell.run_id = run.info.run_id
    params = [Param(k, v) for k, v in tracking.flatten(cell.container).items()]
    for i in range(0, len(params), 100):
        client.log_batch(cell.run_id, params=params[i:i + 100])


def _fail(client, cell: Cell, e: Exception) -> dict:
    """Record a cell FAILED with its error in the `vip.error` tag."""
    client.set_tag(cell.run_id, Tag.ERROR, f"{type(e).__name__}: {e}"[:5000])
    client.set_terminated(cell.run_id, "FAILED")
    print(f"[vip] {cell.name}: FAILED: {type(e).__name__}: {e}", file=sys.stderr)
    return {"failed": str(e)}


def _log_cell(client, run_id, cfg, container, log, frame, per_trial, agg, timings, tracking_cfg,
              differences: dict | None = None, solo_run: str | None = None) -> None:
    """The cell's aggregates, timings, per-trial metrics (`trial_<m>`, step = trial, unless
    `tracking.log_trial_metrics` is false) and, given its solo run, its differences from it with
    the `vip.diffs_solo_run` tag (vip.baseline), in batched writes; then its artifacts in one upload."""
    from mlflow.entities import Metric, RunTag

    now = int(time.time() * 1000)
    ms = [Metric(k, float(v), now, 0) for k, v in {**agg, **timings, **(differences or {})}.items()]
    if tracking_cfg.get("log_trial_metrics", True):
        for col in per_trial.columns:
            for i, v in enumerate(per_trial[col].to_numpy()):
                ms.append(Metric(f"trial_{col}", float(v), now, int(per_trial.index[i])))
    tags = [RunTag(Tag.DIFFS_SOLO_RUN, solo_run)] if solo_run else []
    for i in range(0, len(ms), 900):
        client.log_batch(run_id, metrics=ms[i:i + 900], tags=tags if i == 0 else [])
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "config.yaml").write_text(config_yaml(container))
        per_trial.to_csv(tmp / Artifact.PER_TRIAL)
        if tracking_cfg.get("log_trials", True):
            log.save(tmp / Artifact.TRIAL_LOG, frame)
        if tracking_cfg.get("log_plots", True):
            from vip.plots import phase_plot  # lazy: matplotlib (~1 s), only for cells that plot

            phase_plot(frame, tmp / Artifact.PHASE_PLOT,
                       title=f"{cfg.pilot.name} / {cfg.assistant.name} (seed {cfg.trial.seed})")
        client.log_artifacts(run_id, str(tmp))


class ModelCheck:
    """Collects the registered models a sweep names (while validating) and checks them at once.

    Preflight calls it once per cell — every cell of a cell group included — so every model any
    listed pilot or assistant references is checked before anything runs."""

    def __init__(self):
        self.refs: dict[str, str | None] = {}
        self.tracking: dict | None = None

    def __call__(self, cfg) -> RunConfig:
        rc = validate(cfg)
        self.tracking = rc.tracking
        sections = [rc.pilot, rc.assistant, {"_target_": rc.crash_predictor.target, **rc.crash_predictor.kwargs}]
        for s in sections:
            model = s.get("model")
            if s.get("_target_") and isinstance(model, str) and model:
                self.refs.setdefault(model, _with_profile(s.get("train_command") or _train_hint(s["_target_"], model),
                                                          model))
        return rc

    def check(self) -> None:
        """Fail before anything runs if a named model is not in the registry (or is pickled)."""
        if not self.refs or self.tracking is None:
            return
        try:
            tracking.prepare_store(self.tracking)
            for model, hint in self.refs.items():
                registry.check(model, hint)
        except (registry.ModelNotRegistered, registry.RegistryUnavailable, tracking.StoreUnreachable) as e:
            fail("vip.run", str(e))


def _with_profile(command: str | None, model: str) -> str | None:
    """A `vip.train` command for a model named by a profile's alias, with that profile."""
    alias = parse(model)[1]
    if command and command.startswith("python -m vip.train") and alias in ("quick", "paper") \
            and "profile=" not in command:
        return f"{command} profile={alias}"
    return command


def _train_hint(target: str, model: str) -> str | None:
    """The builder module's own `train_command(model)`, if it has one."""
    import importlib

    fn = getattr(importlib.import_module(target.rpartition(".")[0]), "train_command", None)
    return fn(model) if callable(fn) else None
