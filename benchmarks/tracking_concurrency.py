"""Many concurrent MLflow writers: the sqlite default vs the tracking server (PostgreSQL backend).

    python benchmarks/tracking_concurrency.py                       # writers 2,4,8; 5 runs each
    python benchmarks/tracking_concurrency.py --writers 4,16 --runs 10 --metrics 200
    python benchmarks/tracking_concurrency.py --backends sqlite-fresh --writers 4   # the race

N processes each log K runs shaped like a cell of `vip.run`: 40 params, M metrics in one
`log_batch` (M/2 per-trial steps), one small artifact, then end the run FINISHED. All processes
import MLflow first and start together (a barrier), so the wall time is the logging alone.
Afterwards the store is read back: a run missing, not FINISHED or with fewer metrics than logged
counts as lost.

Backends:
  sqlite        the default store, created once beforehand in the parent (as SweepTracking does)
  sqlite-fresh  no store beforehand: every writer opens a brand-new sqlite file at once
  server        `mlflow server` + PostgreSQL started by vip.server on free 127.0.0.1 ports
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path

os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
EXPERIMENT = "bench"


def writer(uri: str, exp_name: str, index: int, runs: int, metrics: int, barrier, out) -> None:
    import mlflow
    from mlflow.entities import Metric, Param
    from mlflow.tracking import MlflowClient

    sys.stdout = open(os.devnull, "w")  # MLflow prints a "View run ... at" line per run on a server
    errors: list[str] = []
    done = 0
    try:
        barrier.wait(timeout=300)
    except Exception as e:  # noqa: BLE001
        out.put({"index": index, "done": 0, "errors": [f"barrier: {e}"], "elapsed": 0.0})
        return
    t0 = time.perf_counter()
    try:
        mlflow.set_tracking_uri(uri)
        client = MlflowClient()
        exp = client.get_experiment_by_name(exp_name)
        if exp is not None:
            exp_id = exp.experiment_id
        else:
            try:
                exp_id = client.create_experiment(exp_name)
            except mlflow.exceptions.MlflowException:  # created meanwhile by another writer
                exp_id = client.get_experiment_by_name(exp_name).experiment_id
    except Exception as e:  # noqa: BLE001
        errors.append(f"setup: {type(e).__name__}: {str(e)[:200]}")
        out.put({"index": index, "done": 0, "errors": errors, "elapsed": time.perf_counter() - t0})
        return
    tmp = Path(tempfile.mkdtemp(prefix="bench-art-"))
    (tmp / "per_trial_metrics.csv").write_text("trial,crashes\n" + "".join(f"{i},{i % 3}\n" for i in range(20)))
    for k in range(runs):
        try:
            run = client.create_run(exp_id, run_name=f"w{index}-r{k}", tags={"bench.writer": str(index)})
            rid = run.info.run_id
            now = int(time.time() * 1000)
            params = [Param(f"p{j}", str(j * index)) for j in range(40)]
            ms = [Metric(f"m{j % 2}", float(j), now, j // 2) for j in range(metrics)]
            for i in range(0, len(ms), 900):
                client.log_batch(rid, metrics=ms[i:i + 900], params=params if i == 0 else [])
            client.log_artifact(rid, str(tmp / "per_trial_metrics.csv"))
            client.set_terminated(rid, "FINISHED")
            done += 1
        except Exception as e:  # noqa: BLE001
            errors.append(f"{type(e).__name__}: {str(e).splitlines()[0][:200] if str(e) else ''}")
    shutil.rmtree(tmp, ignore_errors=True)
    out.put({"index": index, "done": done, "errors": errors, "elapsed": time.perf_counter() - t0})


def verify(uri: str, exp_name: str, expected_runs: int, metrics: int) -> dict:
    """Read the store back: how many runs are FINISHED with every metric step present."""
    from mlflow.tracking import MlflowClient

    try:
        client = MlflowClient(uri)
        exp = client.get_experiment_by_name(exp_name)
        if exp is None:
            return {"found": 0, "complete": 0, "lost": expected_runs, "verify_error": "no experiment"}
        runs = client.search_runs([exp.experiment_id], max_results=50000)
        complete = 0
        for r in runs:
            if r.info.status != "FINISHED":
                continue
            hist = client.get_metric_history(r.info.run_id, "m0")
            if len(hist) == (metrics + 1) // 2:
                complete += 1
        return {"found": len(runs), "complete": complete, "lost": expected_runs - complete}
    except Exception as e:  # noqa: BLE001
        return {"found": 0, "complete": 0, "lost": expected_runs, "verify_error": f"{type(e).__name__}: {e}"[:300]}


def prepare_sqlite(path: Path) -> str:
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{path}"
    client = MlflowClient(uri)
    client.create_experiment(EXPERIMENT, artifact_location=(path.parent / "artifacts").as_uri())
    return uri


def one_case(backend: str, uri: str, writers: int, runs: int, metrics: int, exp_name: str) -> dict:
    ctx = mp.get_context("spawn")
    barrier = ctx.Barrier(writers)
    out = ctx.Queue()
    procs = [ctx.Process(target=writer, args=(uri, exp_name, i, runs, metrics, barrier, out)) for i in range(writers)]
    for p in procs:
        p.start()
    results = [out.get(timeout=1800) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    wall = max(r["elapsed"] for r in results)
    done = sum(r["done"] for r in results)
    errors = [e for r in results for e in r["errors"]]
    check = verify(uri, exp_name, writers * runs, metrics)
    return {"backend": backend, "writers": writers, "runs_each": runs, "metrics_per_run": metrics,
            "runs_ok": done, "errors": len(errors), "error_kinds": sorted(set(e[:120] for e in errors))[:5],
            "wall_s": round(wall, 2), "runs_per_s": round(done / wall, 1) if wall > 0 else None, **check}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--backends", default="sqlite,server", help="comma list: sqlite, sqlite-fresh, server")
    ap.add_argument("--writers", default="2,4,8", help="comma list of concurrent writer processes")
    ap.add_argument("--runs", type=int, default=5, help="runs per writer")
    ap.add_argument("--metrics", type=int, default=100, help="metric values per run (one log_batch)")
    ap.add_argument("--json", help="also write the results to this JSON file")
    a = ap.parse_args(argv)
    writers = [int(x) for x in a.writers.split(",")]
    backends = a.backends.split(",")
    results = []
    scratch = Path(tempfile.mkdtemp(prefix="vip-bench-"))
    scratch.chmod(0o755)  # PostgreSQL may run as another user and must reach its data directory
    os.chdir(scratch)  # sqlite-fresh writers create default ./mlruns artifact folders here
    state = None
    try:
        if "server" in backends:
            from vip import server

            state = server.start(scratch / "server", port=0)
            print(f"server {state.uri} up in {state.startup_s['total']:.1f} s "
                  f"(PostgreSQL {state.startup_s['postgres']:.1f} s, MLflow {state.startup_s['mlflow']:.1f} s)")
        for backend in backends:
            for n in writers:
                case = scratch / f"{backend}-{n}"
                case.mkdir()
                exp_name = f"{EXPERIMENT}-{backend}-{n}"
                if backend == "sqlite":
                    uri = prepare_sqlite(case / "mlflow.db")
                    exp_name = EXPERIMENT
                elif backend == "sqlite-fresh":
                    uri = f"sqlite:///{case / 'mlflow.db'}"
                elif backend == "server":
                    uri = state.uri
                    from mlflow.tracking import MlflowClient

                    MlflowClient(uri).create_experiment(exp_name)  # once, as SweepTracking does
                else:
                    raise SystemExit(f"unknown backend {backend!r}")
                r = one_case(backend, uri, n, a.runs, a.metrics, exp_name)
                results.append(r)
                print(f"{backend:13s} writers={n:3d}  runs ok {r['runs_ok']:4d}/{n * a.runs:<4d} "
                      f"errors {r['errors']:3d}  complete in store {r['complete']:4d}  "
                      f"{r['wall_s']:7.2f} s  {r['runs_per_s'] or 0:6.1f} runs/s"
                      + (f"  e.g. {r['error_kinds'][0]}" if r["error_kinds"] else "")
                      + (f"  verify: {r['verify_error']}" if r.get("verify_error") else ""), flush=True)
    finally:
        if state is not None:
            from vip import server

            server.stop(state.root)
        shutil.rmtree(scratch, ignore_errors=True)
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    raise SystemExit(main())
