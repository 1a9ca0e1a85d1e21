"""A sweep of 4 concurrent submitit_local jobs logging to an MLflow server with a PostgreSQL backend.

Needs Debian's `postgresql` package (initdb, pg_ctl) and `psycopg2-binary`; skipped otherwise.
Run with `pytest -m server tests/test_scale_out.py` (CI installs PostgreSQL first).
"""
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

from vip import server

pytestmark = pytest.mark.server


def _missing() -> str | None:
    if server.pg_bindir() is None:
        return "PostgreSQL is not installed: initdb/pg_ctl not found (Debian: apt-get install -y postgresql)"
    try:
        import psycopg2  # noqa: F401  (MLflow's PostgreSQL driver)
    except ImportError:
        return "psycopg2 is not installed (pip install psycopg2-binary)"
    if shutil.which("runuser") is None and os.geteuid() == 0:
        return "running as root without runuser: cannot run PostgreSQL as the postgres user"
    return None


@pytest.fixture(scope="module")
def tracking_server():
    """PostgreSQL + `mlflow server` on free 127.0.0.1 ports in a scratch folder; always torn down."""
    reason = _missing()
    if reason:
        pytest.skip(reason)
    # not under pytest's tmp_path: its parents are private to root, and PostgreSQL runs as `postgres`
    root = Path(tempfile.mkdtemp(prefix="vip-server-"))
    root.chmod(0o755)
    try:
        state = server.start(root, port=0)
        print(f"\ntracking server {state.uri} started in {state.startup_s['total']:.1f} s "
              f"(PostgreSQL {state.startup_s['postgres']:.1f} s, MLflow {state.startup_s['mlflow']:.1f} s)")
        yield state
    finally:
        server.stop(root)
        shutil.rmtree(root, ignore_errors=True)


def test_four_concurrent_submitit_jobs_against_the_server(tracking_server, tmp_path, record_property):
    from mlflow.tracking import MlflowClient

    record_property("server_startup_s", tracking_server.startup_s)
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "HYDRA_FULL_ERROR": "0",
           "VIP_TRACKING_URI": tracking_server.uri}
    args = ["-m", "experiment=smoke", "trial.seed=0,1", "trial.duration_s=5", "tracking=server",
            "hydra/launcher=local", "tracking.log_plots=false"]
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "vip.run", *args], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=600)
    print(f"4-job sweep against the server: {time.perf_counter() - t0:.1f} s")
    assert r.returncode == 0, r.stderr[-3000:]
    assert not (tmp_path / "outputs" / "mlflow.db").exists()  # nothing went to the local default

    # four separate processes (submitit_local: one job folder per job, named by its PID)
    folders = [p for p in (tmp_path / "outputs" / "multirun").glob("*/*/.submitit/*") if p.name.isdigit()]
    assert len({p.name for p in folders}) == 4

    # everything read back through the REST API
    client = MlflowClient(tracking_server.uri)
    exp = client.get_experiment_by_name("smoke")  # experiment=smoke's own experiment
    runs = client.search_runs([exp.experiment_id])
    parents = [x for x in runs if x.data.tags.get("vip.kind") == "sweep"]
    cells = [x for x in runs if x.data.tags.get("vip.kind") == "cell"]
    assert len(parents) == 1 and len(cells) == 4
    assert parents[0].info.status == "FINISHED"
    assert parents[0].data.tags.get("vip.children_finished") == "4"
    assert sorted((c.data.params["assistant.name"], c.data.params["trial.seed"]) for c in cells) == [
        ("none", "0"), ("none", "1"), ("pd", "0"), ("pd", "1")]
    for c in cells:
        assert c.info.status == "FINISHED"
        assert c.data.tags["mlflow.parentRunId"] == parents[0].info.run_id
        assert c.info.artifact_uri.startswith("mlflow-artifacts:")  # proxied by the server
        assert {"crashes", "mean_abs_theta_deg"} <= set(c.data.metrics)
        assert {a.path for a in client.list_artifacts(c.info.run_id)} >= {
            "config.yaml", "per_trial_metrics.csv", "trials.parquet"}
        csv = client.download_artifacts(c.info.run_id, "per_trial_metrics.csv", str(tmp_path / c.info.run_id))
        per_trial = pd.read_csv(csv, index_col=0)
        assert len(per_trial) == 3  # experiment=smoke: 3 trials per cell
        for col in per_trial.columns:  # per-trial metric histories match the artifact
            hist = sorted(client.get_metric_history(c.info.run_id, f"trial_{col}"), key=lambda m: m.step)
            assert [m.step for m in hist] == list(per_trial.index)
            assert [m.value for m in hist] == pytest.approx(per_trial[col].astype(float).tolist(), nan_ok=True)
        # and the files are in the server's artifact destination on disk
        assert (Path(tracking_server.artifacts) / exp.experiment_id / c.info.run_id / "artifacts"
                / "per_trial_metrics.csv").exists()
