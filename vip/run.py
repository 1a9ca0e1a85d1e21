"""Run cells of the co-performance study: `python -m vip.run [-m] group=option key=value ...`.

One cell = pilot × assistant × crash predictor × trial parameters → B trials simulated in
lockstep → per-trial and per-cell metrics → one MLflow run (nested under the sweep's parent run
in multirun mode). Every config is composed and validated before anything runs, so a typo or an
out-of-range value costs one line and a non-zero exit, never a half-finished sweep.
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from vip.cli import fail, run_app
from vip.config import RunConfig, build_policy, to_container, validate

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


def semantic_config(c: dict) -> dict:
    """The parts of a resolved config that determine a cell's numbers (the resume key's input)."""
    return {k: c[k] for k in ("physics", "trial", "pilot", "assistant", "crash_predictor")}


def baseline_key(semantic: dict) -> str:
    """Cells sharing physics, trial parameters and pilot pair trial by trial with one solo baseline."""
    from vip import tracking

    return tracking.resume_key({k: semantic[k] for k in ("physics", "trial", "pilot")})


def build_cell(rc: RunConfig):
    """Instantiate the cell's policies (pilot, assistant or None, crash gate or None)."""
    from vip.sim.engine import CrashGate

    pilot = build_policy(rc.pilot, "pilot")
    assistant = build_policy(rc.assistant, "assistant")
    spec = rc.crash_predictor
    gate = None
    if spec.target is not None:
        predictor = build_policy({"_target_": spec.target, **spec.kwargs}, "crash_predictor")
        gate = CrashGate(predictor=predictor, gate=spec.gate, evaluate=spec.evaluate)
    return pilot, assistant, gate


def simulate_cell(rc: RunConfig):
    """Simulate one cell; returns (TrialLog, per-trial metrics frame, aggregate dict, timings)."""
    from vip import metrics
    from vip.sim.engine import simulate

    t0 = time.perf_counter()
    pilot, assistant, gate = build_cell(rc)
    _single_thread_torch()
    t1 = time.perf_counter()
    log = simulate(rc.physics, rc.trial, pilot, assistant, gate)
    t2 = time.perf_counter()
    frame = log.to_frame()
    per_trial = metrics.per_trial(frame)
    agg = metrics.aggregate(per_trial)
    timings = {"time_build_s": t1 - t0, "time_simulate_s": t2 - t1, "time_metrics_s": time.perf_counter() - t2}
    return log, frame, per_trial, agg, timings


def _single_thread_torch() -> None:
    """One torch thread per job: two busy threads per job on two cores slow a sweep down ~4×."""
    if "torch" in sys.modules:
        import torch

        torch.set_num_threads(1)


def run_cell(cfg: DictConfig):
    """Hydra task: one cell → one MLflow run. A failing cell is recorded FAILED; the sweep goes on."""
    import mlflow
    from mlflow.tracking import MlflowClient

    from vip import tracking

    rc = validate(cfg)
    exp_id = tracking.prepare_store(rc.tracking)
    container = to_container(cfg)  # resolved once, without the hydra node
    semantic = semantic_config(container)
    key = tracking.resume_key(semantic)
    parent = os.environ.get(tracking.PARENT_ENV)
    run_name = f"{rc.pilot['name']}/{rc.assistant['name']}"
    if not rc.force:
        done = tracking.finished_run_with_key(exp_id, key)
        if done is not None:
            print(f"[vip] {run_name} seed={rc.trial.seed}: already FINISHED as run {done.info.run_id} "
                  f"(same resume key {key}); skipped (force=true reruns it)")
            return {"skipped": done.info.run_id}
    tags = {
        "vip.kind": "cell",
        "vip.resume_key": key,
        "vip.baseline_key": baseline_key(semantic),
        "vip.pilot": rc.pilot["name"],
        "vip.assistant": rc.assistant["name"],
        "vip.crash_predictor": str(cfg.crash_predictor.name),
        "vip.seed": str(rc.trial.seed),
        "vip.git_commit": tracking.git_commit(),
        "vip.sweep_id": os.environ.get(tracking.SWEEP_ENV, ""),
    }
    mlflow.end_run()  # a reused worker process must not carry an active run over
    run = mlflow.start_run(experiment_id=exp_id, run_name=run_name, tags=tags,
                           parent_run_id=parent, nested=parent is not None)
    client = MlflowClient()
    try:
        mlflow.log_params(tracking.flatten(container))
        log, frame, per_trial, agg, timings = simulate_cell(rc)
        _log_cell(client, run.info.run_id, cfg, container, log, frame, per_trial, agg, timings, rc.tracking)
        mlflow.end_run("FINISHED")
        from vip.baseline import fill_differences

        fill_differences(exp_id, tags["vip.baseline_key"])
        print(f"[vip] {run_name} seed={rc.trial.seed}: crashes={agg['crashes']:.0f} "
              f"mean|θ|={agg['mean_abs_theta_deg']:.1f}° ({timings['time_simulate_s']:.2f} s)")
        return agg
    except Exception as e:  # record, then let the sweep continue
        mlflow.set_tag("vip.error", f"{type(e).__name__}: {e}"[:5000])
        mlflow.end_run("FAILED")
        print(f"[vip] {run_name}: FAILED: {type(e).__name__}: {e}", file=sys.stderr)
        if parent is None:
            raise
        return {"failed": str(e)}


def _log_cell(client, run_id, cfg, container, log, frame, per_trial, agg, timings, tracking_cfg) -> None:
    import mlflow
    from mlflow.entities import Metric

    now = int(time.time() * 1000)
    ms = [Metric(k, float(v), now, 0) for k, v in {**agg, **timings}.items()]
    for col in per_trial.columns:
        for i, v in enumerate(per_trial[col].to_numpy()):
            ms.append(Metric(f"trial_{col}", float(v), now, int(per_trial.index[i])))
    for i in range(0, len(ms), 900):
        client.log_batch(run_id, metrics=ms[i:i + 900])
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(container)))
        per_trial.to_csv(tmp / "per_trial_metrics.csv")
        if tracking_cfg.get("log_trials", True):
            log.save(tmp / "trials.parquet")
        if tracking_cfg.get("log_plots", True):
            from vip.plots import phase_plot

            phase_plot(frame, tmp / "phase_plot.png",
                       title=f"{cfg.pilot.name} / {cfg.assistant.name} (seed {cfg.trial.seed})")
        mlflow.log_artifacts(str(tmp))


class ModelCheck:
    """Collects the registered models a sweep names (while validating) and checks them at once."""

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
                self.refs.setdefault(model, s.get("train_command") or _train_hint(s["_target_"], model))
        return rc

    def check(self) -> None:
        """Fail before anything runs if a named model is not in the registry."""
        if not self.refs or self.tracking is None:
            return
        from vip import registry, tracking

        tracking.prepare_store(self.tracking)
        for model, hint in self.refs.items():
            try:
                registry.resolve(model, hint)
            except registry.ModelNotRegistered as e:
                fail("vip.run", str(e))


def _train_hint(target: str, model: str) -> str | None:
    """The builder module's own `train_command(model)`, if it has one."""
    import importlib

    fn = getattr(importlib.import_module(target.rpartition(".")[0]), "train_command", None)
    return fn(model) if callable(fn) else None


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="config")
def _hydra_main(cfg: DictConfig):
    return run_cell(cfg)


def main(argv: list[str] | None = None) -> None:
    models = ModelCheck()
    run_app("vip.run", CONF_DIR, "config", _hydra_main, models, argv, after_preflight=models.check)


if __name__ == "__main__":
    main()
