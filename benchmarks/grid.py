"""Grid benchmark: wall time of a whole sweep at 3 and at 30 trials per cell.

Runs `python -m vip.run -m experiment=<experiment> trial.n_trials=N` into a fresh MLflow store
in a scratch directory, created before the clock starts (as `make grid`'s store exists since
training: creating a store's schema takes ~3 s, which no grid pays) (the registered models are
read from the project's store through
`tracking.registry_uri`, so train them first: make models pilots), then prints the sweep's wall
time, the per-cell wall, and the share of time spent outside the simulation (process start-up,
composing configs, model loading, logging): 1 − Σ simulate / (workers × wall), the networks'
share (Σ of the pilot, assistant and crash-predictor `act` calls, `time_net_*_s`, over workers ×
wall) and the floor: that Σ over the workers, the wall if everything but the networks were free.
Cells simulated together (a cell group, `assistants=[...]`; tag `vip.cell_group`) share one wall:
the group's first run start → last run end, divided by its cells, is each cell's wall; a cell
run alone has its own run start → end. Σ simulate is the sum of the runs' `time_simulate_s`
(a grouped cell's share of its group's one engine call, so the shares add up to the calls).
`--runtime torch|onnx|auto` runs the sweep with `inference.runtime=<runtime>` (without it: the
config's default), so the grid can be timed under each runtime.
A second table says where the time outside the simulation goes, in seconds: before the jobs
(process start-up, the preflight's composing and validating, the model check: command start →
the sweep's parent run), and per cell group (means over the groups) its job's start (parent run
→ its first cell run, less its preparing; with more groups than workers, the later ones'
waiting too), preparing (`group_time_prepare_s`: composing or looking up and validating its
cells, resume keys), creating its runs (first → last run start),
building its policies (`group_time_build_s`: model loading, runtime export) and logging (last run
start + build + simulate → last run end: metrics, artifacts, differences); after the jobs: the
last run's end → the command's (the sweep's end, its gap-filling, shutdown). The host's speed
varies by up to ±20 % within hours here, so compare figures of one run with another's phase by
phase, with the networks' seconds as the gauge of the host's speed.
Usage: python benchmarks/grid.py [--experiment digital_twins] [--trials 3 30] [--workers 2] [--runtime onnx] [-- override ...]
e.g. python benchmarks/grid.py --trials 3 -- 'assistants=[none,sac],[ddpg,pd]'
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import vip.tracking  # noqa: F401  (quiets the store's schema-creation chatter)
from vip.policies.inference import RUNTIMES

ROOT = Path(__file__).resolve().parent.parent


def sweep(experiment: str, n_trials: int, workers: int, extra: list[str]) -> dict:
    import mlflow

    with tempfile.TemporaryDirectory() as tmp:
        store = f"sqlite:///{tmp}/mlflow.db"
        args = [sys.executable, "-m", "vip.run", "-m", f"experiment={experiment}", f"trial.n_trials={n_trials}",
                f"hydra.launcher.n_jobs={workers}", f"tracking.uri={store}",
                f"tracking.artifact_root={tmp}/mlartifacts", f"hydra.sweep.dir={tmp}/multirun", *extra]
        env = {**os.environ, "VIP_REGISTRY_URI": os.environ.get(
            "VIP_REGISTRY_URI", f"sqlite:///{ROOT}/outputs/mlflow.db")}
        mlflow.set_tracking_uri(store)
        mlflow.search_experiments()  # creates the store's schema, outside the timed sweep
        t, started = time.perf_counter(), time.time()
        r = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t
        if r.returncode != 0:
            print(r.stderr[-3000:], file=sys.stderr)
            raise SystemExit(f"grid benchmark: the sweep failed (exit {r.returncode})")
        mlflow.set_tracking_uri(store)
        runs = mlflow.search_runs(search_all_experiments=True, filter_string="tags.`vip.kind` = 'cell'")
        parent = mlflow.search_runs(search_all_experiments=True, filter_string="tags.`vip.kind` = 'sweep'")
    group = runs["tags.vip.cell_group"] if "tags.vip.cell_group" in runs else runs["run_id"]
    runs = runs.assign(group=group.fillna(runs["run_id"]))
    by = runs.groupby("group")
    group_wall = (by["end_time"].max() - by["start_time"].min()).dt.total_seconds()
    per_cell = group_wall / by.size()  # one value per group (per cell run alone)
    sim = runs["metrics.time_simulate_s"].sum()
    nets = {role: runs.get(f"metrics.time_net_{role}_s", 0.0).sum() for role in ("pilot", "assistant", "crash_predictor")}
    net = sum(nets.values())
    return {"cells": len(runs), "groups": len(group_wall), "wall_s": wall,
            "phases": phases(by, parent["start_time"].iloc[0].timestamp() - started, wall, started),
            "cell_mean_s": group_wall.sum() / len(runs), "cell_max_s": per_cell.max(),
            "simulate_s": sim, "outside_share": 1 - sim / (workers * wall),
            "network_share": net / (workers * wall), "floor_s": net / workers, "nets": nets}


def phases(by, parent_start_s: float, wall: float, started: float) -> dict:
    """Seconds outside the simulation by phase (the module's docstring), from the runs' times."""
    first, last_start, last_end = (by[col].agg(how).map(lambda x: x.timestamp() - started)
                                   for col, how in (("start_time", "min"), ("start_time", "max"), ("end_time", "max")))
    one = by.first()  # the group_* metrics: the same on every run of a group (one engine call)
    build, simulate = one["metrics.group_time_build_s"], one["metrics.group_time_simulate_s"]
    prepare = one.get("metrics.group_time_prepare_s", 0.0 * first)  # logged by cell groups only
    return {"before jobs": parent_start_s, "job start": (first - parent_start_s - prepare).mean(),
            "prepare": prepare.mean(), "create runs": (last_start - first).mean(), "build": build.mean(),
            "log": (last_end - last_start - build - simulate).mean(), "after jobs": wall - last_end.max()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--experiment", default="digital_twins")
    ap.add_argument("--trials", type=int, nargs="+", default=[3, 30])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runtime", choices=RUNTIMES, help="inference.runtime of the sweep (default: the config's)")
    ap.add_argument("extra", nargs="*", help="more Hydra overrides")
    a = ap.parse_args()
    extra = [*([f"inference.runtime={a.runtime}"] if a.runtime else []), *a.extra]
    print(f"inference.runtime: {a.runtime or 'the config default'}")
    results = {n: sweep(a.experiment, n, a.workers, extra) for n in a.trials}
    print(f"{'trials':>6} {'cells':>6} {'groups':>6} {'wall s':>8} {'cell mean s':>11} {'cell max s':>10} "
          f"{'simulate s':>10} {'outside sim':>11} {'networks':>9} {'floor s':>8}  network s (pilot / assistant / crash)")
    for n, r in results.items():
        nets = " / ".join(f"{v:.1f}" for v in r["nets"].values())
        print(f"{n:>6} {r['cells']:>6} {r['groups']:>6} {r['wall_s']:>8.1f} {r['cell_mean_s']:>11.2f} "
              f"{r['cell_max_s']:>10.2f} {r['simulate_s']:>10.1f} {r['outside_share']:>10.0%} "
              f"{r['network_share']:>9.0%} {r['floor_s']:>8.1f}  {nets}")
    names = list(next(iter(results.values()))["phases"])
    print(f"outside the simulation (s; per group: the groups' mean): {'trials':>6} " + " ".join(f"{k:>11}" for k in names))
    for n, r in results.items():
        print(f"{'':55}{n:>6} " + " ".join(f"{v:>11.1f}" for v in r["phases"].values()))
    if len(results) >= 2:
        lo, hi = min(results), max(results)
        print(f"{hi}-trial grid / {lo}-trial grid wall: {results[hi]['wall_s'] / results[lo]['wall_s']:.2f}× "
              f"(serial in trials would be {hi / lo:.0f}×; budget ≤ 4×)")


if __name__ == "__main__":
    main()
